"""The interior-point back end (solve/ipm.py) against Clarabel, per iteration and per point.

Problems: the paper's time-optimal model (test/ipm_problems.planning_problem) on the
reference route's grid at N about 1,400 and on its pattern tiled 10 times, about 14,000; then
whole plans (plan_route) of the reference route with the paper's Table II setup C and the
default model, by back end. Medians of 5 warm runs (of 3 for the whole default-model plan).
The JIT cold start (numba compiling every kernel into an empty cache) and the start with the
kernels cached on disk are timed in fresh processes. Run: .venv/bin/python benchmarks/bench_ipm.py
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # threads made banded factors 6x slower

import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test"))

from ipm_problems import clarabel_solve, planning_problem, reference_grid  # noqa: E402
from machine import describe  # noqa: E402

from taxi_planner.apps.table2 import table2_params  # noqa: E402
from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.route.load import RouteInput  # noqa: E402
from taxi_planner.route.reference import ReferenceRoute  # noqa: E402
from taxi_planner.solve import ipm_kernels  # noqa: E402
from taxi_planner.solve.ipm import solve_conic  # noqa: E402

TOL = dict(tol_gap_abs=1e-6, tol_gap_rel=1e-6, tol_feas=1e-7)  # the planner's
REPEATS = 5
COLD = """
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {test!r})
from ipm_problems import planning_problem, reference_grid
from taxi_planner.solve.ipm import solve_conic
p = planning_problem(reference_grid(4.0))
t1 = time.perf_counter()
solve_conic(*p.args)
t2 = time.perf_counter()
solve_conic(*p.args)
t3 = time.perf_counter()
print(t2 - t1 - (t3 - t2))
"""


def median(fn, repeats: int = REPEATS):
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def cold_start() -> tuple[float, float]:
    """Seconds the first solve costs more than the second: into an empty numba cache (the
    compilation), and again with the cache that run wrote (loading the kernels)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        code = COLD.format(test=str(ROOT / "test"))
        runs = [float(subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                     capture_output=True, text=True).stdout.split()[-1])
                for _ in range(2)]
    return runs[0], runs[1]


def conic_rows() -> None:
    print(f"{'N':>6} {'vars':>6} {'rows':>6} | {'solver':>8} {'iters':>5} {'solve ms':>9} "
          f"{'ms/iter':>8} {'us/point':>9} {'objective':>14}")
    per_point = {}
    for tiles in (1, 10):
        grid = reference_grid(tiles=tiles)
        p = planning_problem(grid)
        n = grid.n_points
        head = f"{n:6d} {p.A.shape[1]:6d} {p.A.shape[0]:6d} |"
        solve_conic(*p.args, **TOL)  # compile (or load) the kernels first
        t, r = median(lambda p=p: solve_conic(*p.args, **TOL))
        per_point[n] = t / n
        print(f"{head} {'ipm':>8} {r.iterations:5d} {t * 1e3:9.1f} "
              f"{t / r.iterations * 1e3:8.2f} {t / n * 1e6:9.1f} {r.objective:14.9f}"
              f"  (setup {r.setup_time * 1e3:.1f} ms of it)")
        for name, opts in (("clarabel", {}),
                           ("cl-norf", dict(iterative_refinement_enable=False))):
            t, c = median(lambda p=p, opts=opts: clarabel_solve(p, **TOL, **opts))
            print(f"{head} {name:>8} {c.iterations:5d} {t * 1e3:9.1f} "
                  f"{t / c.iterations * 1e3:8.2f} {t / n * 1e6:9.1f} {c.obj_val:14.9f}")
    small, large = sorted(per_point)
    print(f"ipm cost per point, N = {large} over N = {small}: "
          f"{per_point[large] / per_point[small]:.2f}")


def plan_rows() -> None:
    x, y = ReferenceRoute().points()
    route = RouteInput(x, y, "reference")
    print(f"\n{'plan':>8} {'solver':>8} {'median ms':>10} {'solve ms':>9} {'travel s':>10}")
    for name, params, repeats in (("C", table2_params(), REPEATS), ("default", Params(), 3)):
        for solver in ("clarabel", "ipm"):
            chosen = params.replace("planner", solver=solver)
            plan_route(route, chosen)
            t, plan = median(lambda chosen=chosen: plan_route(route, chosen), repeats)
            summary = plan.summary
            print(f"{name:>8} {solver:>8} {t * 1e3:10.1f} "
                  f"{summary.get('solve_time_s', float('nan')) * 1e3:9.1f} "
                  f"{summary['travel_time_s']:10.4f}")


def main() -> None:
    print(f"machine: {describe('clarabel', 'numba')} (compiled: {ipm_kernels.USE_COMPILED})")
    compile_s, cached_s = cold_start()
    print(f"numba cold start: {compile_s:.2f} s compiling; {cached_s:.2f} s loading the cache")
    conic_rows()
    plan_rows()


if __name__ == "__main__":
    main()
