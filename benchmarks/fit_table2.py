"""Fit what the paper leaves open to all eight numbers of its Table II at once.

Each evaluation is the four solves T, C, HT, HC (paper cornering model, power line (28) as
table2_params builds it). The residuals are the relative deviations of the four times and
four fuels from the paper's; scipy.optimize.least_squares (trust region, bounds) fits the
free parameters within physically plausible ranges (docs/calibration.md).

    .venv/bin/python benchmarks/fit_table2.py                 # the calibration, paper grid
    .venv/bin/python benchmarks/fit_table2.py --grid coarse   # 4 m in curves: faster
    .venv/bin/python benchmarks/fit_table2.py --free straight_scale,radius_scale,clothoid,\
rolling_coefficient,log10_heat_limit --set speed_limit=15.43   # try other knobs

Starts from the pre-fit route's shape (SHAPE) at the SPACE start values unless --set says
otherwise; prints each improvement, then the fitted values, the eight residuals (on the
paper grid) and the fuel breakdown.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from taxi_planner.apps.table2 import SETUPS, table2, table2_params
from taxi_planner.errors import InfeasibleError, VerificationError
from taxi_planner.params import Params
from taxi_planner.route.load import RouteInput
from taxi_planner.route.reference import ReferenceRoute

SHAPE = ReferenceRoute(straights=(846.0, 961.0, 746.0, 911.0, 796.0))  # pre-fit, Fig. 2
PAPER = np.array([v for *_, pair in SETUPS for v in pair])
# name: (start, lower bound, upper bound); bounds are the plausible ranges (docs/calibration.md)
SPACE = {
    "straight_scale": (0.8, 0.05, 3.0),  # times SHAPE.straights
    "radius_scale": (1.0, 250.0 / 260.0, 1000.0 / 600.0),  # radii within 250-1000 m
    "clothoid": (60.0, 25.0, 120.0),  # m, steering rate < 0.015 rad/s (paper Fig. 5)
    "rolling_coefficient": (0.012, 0.008, 0.02),  # model notes 8
    "log10_heat_limit": (10.0, 9.0, 11.5),  # N^2 m^2 s
    "speed_limit": (10.29, 10.29, 15.43),  # m/s on straights, 20-30 kt
}
GRIDS = {"paper": (20.0, 2.0), "coarse": (20.0, 4.0)}


def setup(values: dict[str, float], grid: str = "paper") -> tuple[Params, RouteInput, float]:
    """Parameters, route and heat limit for one point of the search space."""
    route = replace(SHAPE, straights=tuple(values["straight_scale"] * s for s in SHAPE.straights),
                    radii=tuple(values["radius_scale"] * r for r in SHAPE.radii),
                    clothoid=values["clothoid"])
    ds_straight, ds_curve = GRIDS[grid]
    params = table2_params(Params(), values["speed_limit"], values["rolling_coefficient"]).replace(
        "planner", ds_straight=ds_straight, ds_curve=ds_curve)
    x, y = route.points()
    return params, RouteInput(x, y, "reference", smooth=True), 10.0 ** values["log10_heat_limit"]


def evaluate(values: dict[str, float], grid: str = "paper") -> tuple[np.ndarray, list[dict]]:
    """(T, C, HT, HC) times and fuels as one array (nan where a setup fails), and the rows."""
    try:
        rows = table2(*setup(values, grid))
    except (InfeasibleError, VerificationError, ValueError):
        return np.full(8, np.nan), []
    out = [np.nan if r["travel_time_s"] is None else v for r in rows
           for v in (r["travel_time_s"], r["fuel_kg"])]
    return np.array(out, dtype=float), rows


def fit(free: list[str], values: dict[str, float], grid: str, max_nfev: int):
    lo = np.array([SPACE[k][1] for k in free])
    hi = np.array([SPACE[k][2] for k in free])
    span = hi - lo
    best = {"cost": np.inf, "values": values}

    def residuals(z: np.ndarray) -> np.ndarray:
        trial = {**values, **dict(zip(free, lo + z * span))}
        out, _ = evaluate(trial, grid)
        res = np.nan_to_num(out / PAPER - 1, nan=0.5)
        cost = float(res @ res)
        if cost < best["cost"]:
            best.update(cost=cost, values=trial)
            shown = ", ".join(f"{k} {trial[k]:.5g}" for k in free)
            print(f"  {np.array2string(100 * res, precision=2)} %  <- {shown}", flush=True)
        return res

    z0 = np.clip((np.array([values[k] for k in free]) - lo) / span, 0.0, 1.0)
    sol = least_squares(residuals, z0, bounds=(0.0, 1.0), diff_step=3e-3, max_nfev=max_nfev)
    return best["values"], sol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--free", default="straight_scale,rolling_coefficient,log10_heat_limit",
                    help=f"comma-separated, from {', '.join(SPACE)}")
    ap.add_argument("--set", default="", help="name=value,... start or fixed values")
    ap.add_argument("--grid", choices=GRIDS, default="paper")
    ap.add_argument("--max-nfev", type=int, default=30)
    args = ap.parse_args()
    values = {k: v[0] for k, v in SPACE.items()}
    for item in filter(None, args.set.split(",")):
        key, val = item.split("=")
        values[key] = float(val)
    free = [k for k in args.free.split(",") if k]
    started = time.perf_counter()
    fitted, sol = fit(free, values, args.grid, args.max_nfev)
    out, rows = evaluate(fitted, "paper")
    print(f"fit: {sol.nfev} evaluations ({sol.njev} Jacobians), "
          f"{time.perf_counter() - started:.0f} s, {args.grid} grid; confirmed on the paper grid")
    params, route, heat = setup(fitted)
    print(json.dumps({"free": free, "values": fitted,
                      "straights_m": [round(fitted["straight_scale"] * s, 1)
                                      for s in SHAPE.straights],
                      "radii_m": [round(fitted["radius_scale"] * r, 1) for r in SHAPE.radii],
                      "heat_limit": heat, "power_slope": params.motor.power_slope,
                      "residual_pct": np.round(100 * (out / PAPER - 1), 3).tolist()}, indent=1))
    for r in rows:
        b = r["breakdown"]
        print(f"{r['name']:3} {r['travel_time_s']:7.1f} s {r['fuel_kg']:7.3f} kg  idle "
              f"{b['idle_kg']:.3f} rolling {b['rolling_kg']:.3f} accel {b['acceleration_kg']:.3f}"
              f" diff {b['differential_kg']:.3f} kg; braking {b['braking_loss_mj']:.1f} MJ, "
              f"coasting {b['coasting_mj']:.1f} MJ, v_max {r['max_speed_mps']:.2f} m/s")


if __name__ == "__main__":
    main()
