"""Replanning latency (issue 10): the core's, cold against warm-started.

Core: the route is loaded; a fuel-optimal plan from the start of the route (default params)
is the previous plan. At 1/4, 1/2 and 3/4 of the route the rest is replanned from the
previous plan's state there (its speed and held acceleration: StartState), cold and
warm-started from the previous plan (plan_route(warm=...)); the latency is plan_route's wall
time (grid preparation, the sequential convex loop, post-processing and verification), the
median and worst of --repeats. On the reference route and on YSSY_r1 (3.2 km, from
../shared/data/routes; left out with a message if absent).

Each measurement is a function returning its rows (core_latency); the JSON holds them per
section ("core"), beside "machine". A node-level measurement (odometry message to new
setpoints over DDS) is meant to be a second section of its own.

Run: `.venv/bin/python benchmarks/bench_replan.py [--repeats 3] [--json out.json]`.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # threads slow the banded solves here

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import Plan, plan_route  # noqa: E402
from taxi_planner.route.load import RouteInput, load_route  # noqa: E402
from taxi_planner.route.schedule import StartState  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "routes"
SHARES = (0.25, 0.5, 0.75)  # replan points, as shares of the route length


def machine() -> dict:
    """Where the numbers come from: platform, CPU model and count, load, library versions."""
    import clarabel
    import scipy

    cpu = platform.processor() or "cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cpu_count": os.cpu_count(),
            "load_average_1min": os.getloadavg()[0], "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__,
            "clarabel": clarabel.__version__,
            "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS")}


def routes() -> list[tuple[str, RouteInput]]:
    """The reference route and, where ../shared has it, YSSY_r1."""
    out = [("reference", load_route("reference"))]
    yssy = SHARED / "YSSY_r1.geojson"
    if yssy.exists():
        out.append(("YSSY_r1", load_route(str(yssy))))
    else:
        print(f"YSSY_r1 left out: {yssy} is absent")
    return out


def state_at(plan: Plan, share: float) -> StartState:
    """The previous plan's state at `share` of its route: s (m), speed, held acceleration."""
    s = share * float(plan.grid.s[-1])
    k = int(np.searchsorted(plan.grid.s, s, side="right")) - 1
    return StartState(s, float(np.interp(s, plan.grid.s, plan.v)), float(plan.a[k]))


def timed(repeats: int, *args, **kwargs) -> tuple[list[float], Plan]:
    """plan_route's wall times (s) over `repeats` calls, and the last plan."""
    times, plan = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        plan = plan_route(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return times, plan


def core_latency(repeats: int) -> list[dict]:
    """Per route and replan point: cold and warm replan latency (ms: median, worst),
    solves, and the warm replan's time and fuel relative to the cold one's."""
    params = Params()
    rows = []
    print(f"core replanning latency, plan_route wall time, median / worst of {repeats}")
    print(f"{'route':>10} {'share':>5} {'s m':>7} {'points':>6} {'cold ms':>15} {'solves':>6} "
          f"{'warm ms':>15} {'solves':>6} {'speed-up':>8} {'d time':>9} {'d fuel':>9} "
          f"{'prep/build/solve ms':>19}")
    for name, route in routes():
        # not timed: the first plan of a process also pays for loading the compiled code
        previous = plan_route(route, params)
        for share in SHARES:
            start = state_at(previous, share)
            cold_t, cold = timed(repeats, route, params, start=start)
            warm_t, warm = timed(repeats, route, params, start=start, warm=previous)
            r = {"route": name, "share": share, "s_m": start.s, "speed_mps": start.speed,
                 "acceleration_mps2": start.acceleration, "points": warm.grid.n_points,
                 "cold_median_ms": statistics.median(cold_t) * 1e3,
                 "cold_worst_ms": max(cold_t) * 1e3, "cold_solves": cold.summary["iterations"],
                 "warm_median_ms": statistics.median(warm_t) * 1e3,
                 "warm_worst_ms": max(warm_t) * 1e3, "warm_solves": warm.summary["iterations"],
                 "warm_start": warm.summary["warm_start"],
                 # of the last warm replan: route preparation, conic builds, solver
                 "warm_prepare_ms": warm.summary["prepare_time_s"] * 1e3,
                 "warm_build_ms": warm.summary["build_time_s"] * 1e3,
                 "warm_solve_ms": warm.summary["solve_time_s"] * 1e3,
                 "warm_start_fallback": warm.summary.get("warm_start_fallback"),
                 "cold_travel_time_s": cold.summary["travel_time_s"],
                 "cold_fuel_kg": cold.summary["fuel_kg"],
                 "travel_time_rel": warm.summary["travel_time_s"] / cold.summary["travel_time_s"]
                 - 1, "fuel_rel": warm.summary["fuel_kg"] / cold.summary["fuel_kg"] - 1}
            rows.append(r)
            print(f"{name:>10} {share:5.2f} {start.s:7.0f} {r['points']:6d} "
                  f"{r['cold_median_ms']:7.0f} / {r['cold_worst_ms']:5.0f} {r['cold_solves']:6d} "
                  f"{r['warm_median_ms']:7.0f} / {r['warm_worst_ms']:5.0f} {r['warm_solves']:6d} "
                  f"{r['cold_median_ms'] / r['warm_median_ms']:7.1f}x "
                  f"{r['travel_time_rel']:9.1e} {r['fuel_rel']:9.1e} "
                  f"{r['warm_prepare_ms']:5.0f} {r['warm_build_ms']:5.0f} {r['warm_solve_ms']:6.0f}"
                  + ("" if r["warm_start"] else f"  cold fallback: {r['warm_start_fallback']}"),
                  flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="plans per measurement")
    parser.add_argument("--json", help="write the machine and every row here")
    args = parser.parse_args()
    where = machine()
    print(f"machine: {where['cpu']}, {where['cpu_count']} CPUs, {where['platform']}, load "
          f"{where['load_average_1min']:.2f}, OPENBLAS_NUM_THREADS={where['openblas_threads']}")
    out = {"machine": where, "core": core_latency(args.repeats)}
    out["machine"]["load_average_1min_after"] = os.getloadavg()[0]
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
