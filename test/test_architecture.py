"""The import-linter contracts (pyproject.toml, checked by `lint-imports` in make test) name
every module of the package: none is outside the layers, so none can import upwards
unnoticed."""

from __future__ import annotations

from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "taxi_planner"


def named_in_layers(contracts: list[dict]) -> set[str]:
    """The dotted names that the layers contracts place in a layer."""
    names = set()
    for contract in contracts:
        if contract["type"] != "layers":
            continue
        for container in contract.get("containers", [""]):
            prefix = f"{container}." if container else ""
            for layer in contract["layers"]:
                names.update(prefix + part.strip() for part in layer.split("|"))
    return names


def modules() -> list[str]:
    """Every module and subpackage of taxi_planner, dotted (no __init__)."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return [m for m in out if m != "taxi_planner"]


def test_every_module_is_in_a_layer():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    names = named_in_layers(config["tool"]["importlinter"]["contracts"])
    missing = [m for m in modules() if m not in names]
    assert not missing, f"modules in no import-linter layer: {missing}"


def test_the_check_sees_a_module_left_out():
    contracts = [{"type": "layers", "layers": ["taxi_planner.a | taxi_planner.b"]},
                 {"type": "layers", "containers": ["taxi_planner.a"], "layers": ["x", "y | z"]}]
    assert named_in_layers(contracts) == {"taxi_planner.a", "taxi_planner.b", "taxi_planner.a.x",
                                          "taxi_planner.a.y", "taxi_planner.a.z"}
