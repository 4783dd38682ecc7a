"""Solver back ends side by side: end to end, and per convex solve (build and solver time).

Setups: the paper's model with the power line, fuel-optimal (Table II setup (i), C), and
the default model, on the reference route. For auto and each conic back end (planner.solver;
reach solves neither setup: it takes the time-optimal paper model only) the median
of REPEATS plans, and over the convex solves of the last plan the median build time and
solver time. Run: `.venv/bin/python benchmarks/bench_backends.py [REPEATS]`.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # threading slows banded solves here

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from machine import describe  # noqa: E402

from taxi_planner.apps.table2 import table2_params  # noqa: E402
from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route, sequential  # noqa: E402
from taxi_planner.route.load import load_route  # noqa: E402
from taxi_planner.solve.backends import BACKENDS  # noqa: E402


def run(route, params: Params, repeats: int) -> tuple[float, dict, list]:
    """Median wall time of plan_route (s), the last plan's summary, its solves' Solutions."""
    solves: list = []
    real = sequential.solve

    def recording(request):
        sol = real(request)
        solves.append(sol)
        return sol

    sequential.solve = recording
    try:
        walls = []
        for _ in range(repeats):
            solves.clear()
            t0 = time.perf_counter()
            plan = plan_route(route, params)
            walls.append(time.perf_counter() - t0)
    finally:
        sequential.solve = real
    return statistics.median(walls), plan.summary, list(solves)


def main() -> None:
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    print(f"machine: {describe('clarabel')}; medians of {repeats}")
    print(f"{'setup':>8} {'solver':>9} {'end to end s':>12} {'solves':>6} {'build ms':>9} "
          f"{'solve ms':>9} {'time s':>11} {'fuel kg':>10}")
    route = load_route("reference")
    for setup, params in (("C (i)", table2_params()), ("default", Params())):
        for name in ("auto", *(name for name in BACKENDS if name != "reach")):
            wall, summary, solves = run(route, params.replace("planner", solver=name), repeats)
            build = statistics.median(s.setup_time for s in solves) * 1e3
            solve = statistics.median(s.solve_time for s in solves) * 1e3
            print(f"{setup:>8} {name:>9} {wall:12.3f} {len(solves):6d} {build:9.1f} "
                  f"{solve:9.1f} {summary['travel_time_s']:11.4f} {summary['fuel_kg']:10.6f}",
                  flush=True)


if __name__ == "__main__":
    main()
