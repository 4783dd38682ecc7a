"""Figures of a batch (matplotlib, PNG): fuel per movement against route length, the day's
cumulative fuel, and the time-fuel trade-off per movement and for the day."""

from __future__ import annotations

from types import ModuleType
from typing import TYPE_CHECKING, Literal

import numpy as np

from ..errors import InputError
from .movements import FrontPoint, MovementRow

if TYPE_CHECKING:  # matplotlib is imported only when a figure is drawn
    from matplotlib.figure import Figure

COLOURS = {"e-taxi (APU)": "tab:green", "engine taxi, one engine": "tab:orange",
           "engine taxi, two engines": "tab:red"}
KEYS: dict[str, Literal["fuel_kg", "engine_taxi_one_kg", "engine_taxi_two_kg"]] = {
    "e-taxi (APU)": "fuel_kg", "engine taxi, one engine": "engine_taxi_one_kg",
    "engine taxi, two engines": "engine_taxi_two_kg"}


def _figure(ncols: int = 1) -> tuple[ModuleType, Figure, np.ndarray]:
    """pyplot, a figure and its row of ncols axes (Agg: no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(6.4 * ncols, 4.2), squeeze=False)
    return plt, fig, axes[0]


def _save(plt: ModuleType, fig: Figure, target: str, dpi: int) -> None:
    fig.tight_layout()
    try:
        fig.savefig(target, dpi=dpi)
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc.strerror})") from None
    finally:
        plt.close(fig)


def plot_fuel_vs_length(rows: list[MovementRow], epsilon: float, target: str,
                        dpi: int = 110) -> None:
    """Fuel per planned movement against its route length, e-taxi and engine taxi."""
    ok = [r for r in rows if r["epsilon"] == epsilon and r["status"] == "planned"]
    plt, fig, (ax,) = _figure()
    length = np.array([r["route_length_m"] for r in ok]) / 1e3
    for label, key in KEYS.items():
        ax.scatter(length, [r[key] for r in ok], s=8, color=COLOURS[label], label=label)
    ax.set_xlabel("route length [km]")
    ax.set_ylabel("fuel per movement [kg]")
    ax.set_title(f"{len(ok)} planned movements, epsilon {epsilon:g}")
    ax.grid(alpha=0.3)
    ax.legend()
    _save(plt, fig, target, dpi)


def plot_cumulative_fuel(rows: list[MovementRow], epsilon: float, target: str,
                         dpi: int = 110) -> None:
    """The day's cumulative fuel against the time of day (each movement counted when it
    ends), or against the movement's order where the movements carry no times."""
    ok = [r for r in rows if r["epsilon"] == epsilon and r["status"] == "planned"]
    timed = all(r["end_s"] is not None for r in ok)
    order = sorted(ok, key=lambda r: (r["end_s"], r["index"]) if timed else r["index"])
    x = (np.array([r["end_s"] for r in order]) / 3600 if timed
         else np.arange(1, len(order) + 1))
    plt, fig, (ax,) = _figure()
    for label, key in KEYS.items():
        total = np.cumsum([r[key] for r in order])
        ax.step(x, total, where="post", color=COLOURS[label],
                label=f"{label}: {total[-1] if total.size else 0:,.0f} kg")
    ax.set_xlabel("time of day [h]" if timed else "movement")
    ax.set_ylabel("cumulative fuel [kg]")
    ax.set_title(f"the day's taxi fuel, {len(ok)} planned movements")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    _save(plt, fig, target, dpi)


def plot_pareto(rows: list[MovementRow], front: list[FrontPoint], target: str,
                dpi: int = 110) -> None:
    """Left: each movement's time-optimal (T, epsilon 1) and fuel-optimal (C, epsilon 0)
    plans joined by a line. Right: the day's totals per setting."""
    by_index: dict[int, dict[float, MovementRow]] = {}
    for r in rows:
        if r["status"] == "planned":
            by_index.setdefault(r["index"], {})[r["epsilon"]] = r
    pairs = [(v[1.0], v[0.0]) for v in by_index.values() if 1.0 in v and 0.0 in v]
    plt, fig, (left, right) = _figure(2)
    for t_plan, c_plan in pairs:
        left.plot([t_plan["travel_time_s"], c_plan["travel_time_s"]],
                  [t_plan["fuel_kg"], c_plan["fuel_kg"]], color="0.7", lw=0.6)
    left.scatter([p[0]["travel_time_s"] for p in pairs], [p[0]["fuel_kg"] for p in pairs],
                 s=8, color="tab:blue", label="T (time-optimal)", zorder=3)
    left.scatter([p[1]["travel_time_s"] for p in pairs], [p[1]["fuel_kg"] for p in pairs],
                 s=8, color="tab:green", label="C (fuel-optimal)", zorder=3)
    left.set_xlabel("travel time [s]")
    left.set_ylabel("APU fuel [kg]")
    left.set_title(f"per movement ({len(pairs)})")
    left.legend()
    hours = [p["travel_time_s"] / 3600 for p in front]
    right.plot(hours, [p["fuel_kg"] for p in front], "o-", color="tab:purple")
    for p, h in zip(front, hours):
        right.annotate(f"eps {p['epsilon']:g}", (h, p["fuel_kg"]), textcoords="offset points",
                       xytext=(4, 4))
    right.set_xlabel("the day's taxi time [h]")
    right.set_ylabel("the day's APU fuel [kg]")
    right.set_title(f"the day's front ({front[0]['movements'] if front else 0} movements)")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    _save(plt, fig, target, dpi)
