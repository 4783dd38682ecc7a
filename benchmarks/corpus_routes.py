"""Every real route through the full default pipeline: plans, or clear errors, counted.

Routes: ../shared/data/routes (6, FlightGear groundnets), ../shared/data/routes_osm (90, OSM
taxiway graphs) and the reference route, each planned with `plan_route` and default Params
(what `taxi-plan plan ROUTE` does). Prints a markdown table (route, outcome, length, points,
smallest fillet R, max deviation, pushback left out, travel time, fuel, wall time) and the
counts, and for every plan its flyability as rechecked after the solve: max motor temperature by
the exact recursion (13), max steering angle and rate, max jerk, and the effort reversals of
F_yf / T_r - T_l (a plan is `flyable` with zero reversals; the other limits are enforced, so a
plan over one of them is a verification error). `--json FILE` also writes the records.
`--prepare-only` stops after route preparation (fast); `--shard K/N` runs every N-th route
from the K-th (K = 0..N-1), for parallel runs.
Run: `.venv/bin/python benchmarks/corpus_routes.py [--only PATTERN]`.
"""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

from machine import describe

from taxi_planner.errors import InfeasibleError, InputError, VerificationError
from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.route.load import load_route
from taxi_planner.route.prepare import prepare_route

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
OUTCOME = {InputError: "input error", InfeasibleError: "infeasible",
           VerificationError: "verification"}


def corpus(only: str | None, shard: str) -> list[str]:
    specs = ["reference"] + [str(p) for d in ("routes", "routes_osm")
                             for p in sorted((DATA / d).glob("*.geojson"))]
    k, n = (int(v) for v in shard.split("/"))
    return [s for s in specs[k::n] if only is None or only in s]


def run_one(spec: str, params: Params, prepare_only: bool) -> dict:
    name = Path(spec).stem
    started = time.perf_counter()
    rec = {"route": name}
    try:
        route = load_route(spec)
        prepared = prepare_route(route, params.planner)
        sm = prepared.smoothed
        rec.update(length_m=float(prepared.grid.s[-1]), points=int(prepared.grid.n_points),
                   min_radius_m=min((c.radius for c in sm.corners), default=None) if sm else None,
                   max_deviation_m=sm.max_deviation if sm else None,
                   pushback_m=sum(prepared.pushback_left_out_m.values()))
        if not prepare_only:
            plan = plan_route(route, params)
            su = plan.summary
            rev = su["reversals"]
            rec.update(travel_time_s=su["travel_time_s"], fuel_kg=su["fuel_kg"],
                       iterations=su["iterations"],
                       max_temp_c=max(su["max_motor_temperature_c"].values()),
                       max_steer_deg=su["max_steering_angle_deg"],
                       max_steer_rate_deg_s=su["max_steering_rate_deg_s"],
                       max_jerk=su["max_jerk_mps3"],
                       reversals=f"{rev['nose_gear_force']} / {rev['differential_torque']}")
            flyable = rev["nose_gear_force"] == 0 and rev["differential_torque"] == 0
        rec["outcome"] = ("prepared" if prepare_only
                          else "plan, flyable" if flyable else "plan, zig-zag")
    except (InputError, InfeasibleError, VerificationError) as exc:
        rec.update(outcome=OUTCOME[type(exc)], reason=str(exc))
    rec["wall_s"] = time.perf_counter() - started
    return rec


def fmt(value, spec: str) -> str:
    return "" if value is None else format(value, spec)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", help="only routes whose path contains this")
    ap.add_argument("--prepare-only", action="store_true")
    ap.add_argument("--shard", default="0/1", help="K/N: every N-th route from the K-th")
    ap.add_argument("--json", help="write the records to this file")
    args = ap.parse_args()
    params = Params()
    print(f"machine: {describe()}")
    print("| route | outcome | length [m] | points | min R [m] | max dev [m] | pushback [m] "
          "| time [s] | fuel [kg] | max temp. [degC] | max steer [deg] | max steer rate [deg/s] "
          "| max jerk [m/s^3] | reversals F_yf / T_diff | wall [s] |")
    print("|---" * 15 + "|")
    records = []
    for spec in corpus(args.only, args.shard):
        r = run_one(spec, params, args.prepare_only)
        records.append(r)
        print(f"| {r['route']} | {r['outcome']} | {fmt(r.get('length_m'), ',.0f')} | "
              f"{fmt(r.get('points'), 'd')} | {fmt(r.get('min_radius_m'), '.1f')} | "
              f"{fmt(r.get('max_deviation_m'), '.2f')} | {fmt(r.get('pushback_m'), '.0f')} | "
              f"{fmt(r.get('travel_time_s'), '.1f')} | {fmt(r.get('fuel_kg'), '.3f')} | "
              f"{fmt(r.get('max_temp_c'), '.1f')} | {fmt(r.get('max_steer_deg'), '.1f')} | "
              f"{fmt(r.get('max_steer_rate_deg_s'), '.1f')} | {fmt(r.get('max_jerk'), '.2f')} | "
              f"{r.get('reversals', '')} | {r['wall_s']:.1f} |", flush=True)
    counts = Counter(r["outcome"] for r in records)
    print("\ncounts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
          + f" of {len(records)}")
    for r in records:
        if "reason" in r:
            print(f"- {r['route']}: {r['outcome']}: {r['reason']}")
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=1))


if __name__ == "__main__":
    main()
