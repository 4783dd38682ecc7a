"""Shared fixtures: reference-route plans are solved once per test session."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from taxi_planner.apps.table2 import HEAT_LIMIT_HT, ROLLING_COEFFICIENT, paper_setup  # noqa: E402
from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.route.load import load_route  # noqa: E402

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def shared_file(*parts: str) -> Path:
    """A file under ../shared/data, or skip the test saying why."""
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared data not available: {path} is absent")
    return path


@pytest.fixture(scope="session")
def reference_route():
    return load_route("reference")


# the paper's problem (33), without the issue-7 limits, and its aircraft's fitted rolling
# coefficient (Table II)
PAPER = paper_setup(Params()).replace("aircraft", rolling_coefficient=ROLLING_COEFFICIENT)


def _plan(route, eps, heat):
    """Reference-route plans with the paper's cornering model (toppra, Table II, analytic)."""
    return plan_route(route, PAPER.replace("planner", epsilon=eps, heat_limit=heat))


@pytest.fixture(scope="session")
def plan_T(reference_route):
    return _plan(reference_route, 1.0, None)


@pytest.fixture(scope="session")
def plan_C(reference_route):
    return _plan(reference_route, 0.0, None)


@pytest.fixture(scope="session")
def plan_HT(reference_route):
    return _plan(reference_route, 1.0, HEAT_LIMIT_HT)


@pytest.fixture(scope="session")
def plan_HC(reference_route):
    return _plan(reference_route, 0.0, HEAT_LIMIT_HT)
