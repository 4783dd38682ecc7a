"""End-to-end planning time (route in, plan out) per setup, route size and solver back end,
with toppra in the same run.

Paper model (zero sideslip, power line (28), no flyability limits): the four Table II setups
T, C, HT and HC on the reference route (1x), its first straight-turn-straight (about 0.3x)
and the reference pattern of five straights and four turns tiled 3 and 10 times; the heat
budget scales with route length. toppra (seidel) solves the time-optimal setup on the same
grid. Default model (sideslip cornering, exact power, temperature, steering and jerk limits):
the reference route and every route in ../shared/data/routes. Every plan through `auto` (what
a user gets) and every back end in `taxi_planner.solve.backends.BACKENDS` (or those named;
reach only where it applies, setup T), medians of --repeats.

Run: `make bench`, or `.venv/bin/python benchmarks/bench_plan.py [--repeats 5]
[--default-repeats 5] [--sizes 0.3,1,3,10] [--backends auto,clarabel] [--json out.json]`.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # threads slow the banded solves here

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

from machine import describe  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))

from toppra_oracle import toppra_time  # noqa: E402

from taxi_planner.apps.table2 import SETUPS, paper_setup  # noqa: E402
from taxi_planner.errors import InfeasibleError, VerificationError  # noqa: E402
from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.route.load import RouteInput, load_route  # noqa: E402
from taxi_planner.route.reference import ReferenceRoute  # noqa: E402
from taxi_planner.solve.backends import BACKENDS  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "routes"


def route_of_size(factor: float) -> ReferenceRoute:
    ref = ReferenceRoute()
    if factor < 1:
        return ReferenceRoute(straights=(ref.straights[0] * 0.5, ref.straights[1] * 0.5),
                              radii=ref.radii[:1], angles_deg=ref.angles_deg[:1])
    k = int(round(factor))
    return ReferenceRoute(straights=ref.straights + ref.straights[1:] * (k - 1),
                          radii=ref.radii * k, angles_deg=ref.angles_deg * k)


def median_time(fn, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def machine() -> str:
    return describe("numpy", "scipy", "cvxpy", "clarabel", "numba", "toppra")


def row(plan, wall: float) -> dict:
    s = plan.summary
    return {"points": plan.grid.n_points, "length_m": float(plan.grid.s[-1]),
            "median_ms": wall * 1e3, "solves": s["iterations"],
            "prepare_ms": s["prepare_time_s"] * 1e3, "build_ms": s["build_time_s"] * 1e3,
            "solve_ms": s["solve_time_s"] * 1e3, "us_per_point": wall / plan.grid.n_points * 1e6,
            "travel_time_s": s["travel_time_s"], "fuel_kg": s["fuel_kg"]}


def applies(solver: str, setup: str) -> bool:
    """reach solves the time-optimal paper model only (T); every other back end all setups."""
    return solver != "reach" or setup == "T"


def cold_start(backends: list[str]) -> dict[str, float]:
    """The first plan of a process per back end (the 0.3x route, setup C; T for reach), which
    pays for importing and loading (or, on a fresh clone, compiling) the numba code: a node
    pays it once at start-up. Every later number is warm."""
    x, y = route_of_size(0.3).points()
    route = RouteInput(x, y, "warm-up")
    out = {}
    for solver in backends:
        params = paper_setup(Params()).replace("planner", power_model="line", solver=solver,
                                               epsilon=1.0 if solver == "reach" else 0.0)
        out[solver], _ = median_time(partial(plan_route, route, params), 1)
        print(f"cold start, {solver}: first plan {out[solver] * 1e3:.0f} ms", flush=True)
    return out


def paper_model(backends: list[str], repeats: int, sizes: list[float]) -> list[dict]:
    print("\npaper model (zero sideslip, power line), end to end, median of "
          f"{repeats}; toppra on the same grid")
    print(f"{'size':>5} {'points':>7} {'setup':>5} {'solver':>9} {'median ms':>10} "
          f"{'solve ms':>9} {'us/point':>9} {'toppra ms':>10} {'vs toppra':>9}")
    rows = []
    for factor in sizes:
        x, y = route_of_size(factor).points()
        route = RouteInput(x, y, f"x{factor}")
        scale = route_of_size(factor).length / ReferenceRoute().length
        for setup, eps, heat, _ in SETUPS:
            heat = None if heat is None else heat * scale  # the HT budget per metre of route
            base = paper_setup(Params()).replace("planner", epsilon=eps, heat_limit=heat,
                                                 power_model="line")
            peer = None
            for solver in (b for b in backends if applies(b, setup)):
                params = base.replace("planner", solver=solver)
                wall, plan = median_time(partial(plan_route, route, params), repeats)
                r = {"size": factor, "setup": setup, "solver": solver, **row(plan, wall)}
                if setup == "T" and peer is None:
                    peer, (t_opt, _) = median_time(partial(toppra_time, plan.grid, params),
                                                   repeats)
                    r["toppra_time_s"] = t_opt
                if setup == "T":
                    r["toppra_ms"] = peer * 1e3
                    r["toppra_ratio"] = wall / peer
                rows.append(r)
                extra = (f"{r['toppra_ms']:10.1f} {r['toppra_ratio']:8.2f}x"
                         if setup == "T" else "")
                print(f"{factor:>5} {r['points']:7d} {setup:>5} {solver:>9} "
                      f"{r['median_ms']:10.1f} {r['solve_ms']:9.1f} {r['us_per_point']:9.1f} "
                      f"{extra}", flush=True)
    return rows


def default_model(backends: list[str], repeats: int) -> list[dict]:
    routes = [("reference", "reference")] + [(p.stem, str(p))
                                             for p in sorted(SHARED.glob("*.geojson"))]
    print(f"\ndefault model (sideslip, exact power, flyability limits), fuel-optimal, "
          f"median of {repeats}")
    print(f"{'route':>14} {'points':>7} {'solver':>9} {'median ms':>10} {'solves':>6} "
          f"{'prepare ms':>10} {'build ms':>9} {'solve ms':>9}")
    rows = []
    for name, spec in routes:
        route = load_route(spec)
        for solver in (b for b in backends if b != "reach"):
            params = Params().replace("planner", solver=solver)
            try:
                wall, plan = median_time(partial(plan_route, route, params), repeats)
            except (InfeasibleError, VerificationError) as exc:  # said, and the run goes on
                rows.append({"route": name, "solver": solver, "failed": str(exc)})
                print(f"{name:>14} {solver:>9} failed: {exc}", flush=True)
                continue
            r = {"route": name, "solver": solver, **row(plan, wall)}
            rows.append(r)
            print(f"{name:>14} {r['points']:7d} {solver:>9} {r['median_ms']:10.1f} "
                  f"{r['solves']:6d} {r['prepare_ms']:10.1f} {r['build_ms']:9.1f} "
                  f"{r['solve_ms']:9.1f}", flush=True)
    return rows


def targets(paper: list[dict], default: list[dict], backends: list[str]) -> None:
    """The planning-time targets (docs/benchmarks.md), per back end."""
    print("\ntargets")
    for solver in backends:
        ref = [r for r in paper if r["solver"] == solver and r["size"] == 1]
        per_point = {r["size"]: r["us_per_point"] for r in paper
                     if r["solver"] == solver and r["setup"] == "T"}
        ours = [r["median_ms"] for r in default if r["solver"] == solver and "failed" not in r]
        out = []
        if ref:  # the 1x route was run
            t = next(r for r in ref if r["setup"] == "T")
            slowest = max(ref, key=lambda r: r["median_ms"])
            out += [f"T at {t['points']} points {t['median_ms']:.0f} ms = "
                    f"{t['toppra_ratio']:.2f}x toppra (target <= 1, goal 1/3)",
                    f"slowest setup {slowest['setup']} {slowest['median_ms']:.0f} ms "
                    "(target 100)"]
        if ours:
            out.append(f"default model worst route median {max(ours):.0f} ms, median over "
                       f"routes {statistics.median(ours):.0f} ms (target 250, goal 100)")
        if 1 in per_point and 10 in per_point:
            out.append(f"us/point at 10x / 1x {per_point[10] / per_point[1]:.2f} "
                       "(target <= 1.3)")
        print(f"{solver:>9}: " + ("; ".join(out) or "no target's rows in this run (1x, 10x "
                                                   "or the default model)"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="paper model")
    parser.add_argument("--default-repeats", type=int, default=5,
                        help="default model (0: leave it out)")
    parser.add_argument("--sizes", default="0.3,1,3,10",
                        help="paper model: route sizes, as factors of the reference route")
    parser.add_argument("--backends", default=",".join(["auto", *BACKENDS]),
                        help=f"comma-separated, of auto, {', '.join(BACKENDS)} (reach: setup T "
                             "only)")
    parser.add_argument("--json", help="write every row here")
    args = parser.parse_args()
    backends = args.backends.split(",")
    print(f"machine: {machine()}, load average {os.getloadavg()[0]:.1f} at the start")
    cold = cold_start(backends)
    sizes = [float(f) for f in args.sizes.split(",")]
    paper = paper_model(backends, args.repeats, [int(f) if f.is_integer() else f for f in sizes])
    default = default_model(backends, args.default_repeats) if args.default_repeats else []
    targets(paper, default, backends)
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine(), "cold_start_s": cold,
                                               "paper_model": paper, "default_model": default},
                                              indent=1))


if __name__ == "__main__":
    main()
