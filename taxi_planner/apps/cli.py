"""`taxi-plan`: plan a route or a day of movements, or reproduce Table II.

Exit codes: 0 success, 2 bad input (one line on stderr), 3 valid but infeasible route.
"""

from __future__ import annotations

import argparse
import csv
import sys

import numpy as np

from ..errors import InputError
from ..params import CORNERING_MODELS, check_value, load_params
from ..plan import Plan, plan_route
from ..route.load import load_route
from ..route.schedule import StartState
from .support import OneLineArgumentParser, report, write_json
from .table2 import format_table2, table2
from .track import compare


def _parser() -> argparse.ArgumentParser:
    p = OneLineArgumentParser(prog="taxi-plan", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=OneLineArgumentParser)
    plan = sub.add_parser("plan", help="plan one route")
    plan.add_argument("route", help="reference, a .csv (x,y in m) or a .geojson (lon/lat)")
    plan.add_argument("--config", help="ROS 2 params file (default: built-in parameters)")
    plan.add_argument("--epsilon", type=float, help="objective weight, 1 = time, 0 = fuel")
    plan.add_argument("--heat-limit", type=float, help="heat budget E_h,max in N^2 m^2 s")
    plan.add_argument("--cornering-model", choices=CORNERING_MODELS)
    plan.add_argument("--json", help="write the plan JSON to FILE, or - for stdout")
    plan.add_argument("--csv", help="write per-point arrays to FILE")
    plan.add_argument("--plot", help="write a figure (PNG) to FILE")
    plan.add_argument("--start-s", type=float, help="plan the rest of the route from this "
                      "arc length S in m (default 0)")
    plan.add_argument("--start-speed", type=float, help="speed V in m/s at the start "
                      "(default planner.start_speed)")
    plan.add_argument("--start-acceleration", type=float, help="acceleration A in m/s^2 at "
                      "the start, held within planner.jerk_max (default free)")
    plan.add_argument("--arrive-by", type=float, help="deadline at the end of the route, "
                      "SECONDS after the start")
    cmp_ = sub.add_parser("compare-track", help="a recorded track against planned profiles")
    cmp_.add_argument("track", help=".geojson LineString in lon/lat with properties.times_s")
    cmp_.add_argument("--config", help="ROS 2 params file (default: built-in parameters)")
    cmp_.add_argument("--cornering-model", choices=CORNERING_MODELS)
    cmp_.add_argument("--json", help="write the comparison JSON to FILE, or - for stdout")
    cmp_.add_argument("--plot", help="write recorded and planned speed against s (PNG)")
    bat = sub.add_parser("batch", help="plan a day of movements on Ray (the batch extra)")
    bat.add_argument("movements", help=".geojson FeatureCollection, one feature a movement")
    bat.add_argument("--config", help="ROS 2 params file (default: built-in parameters)")
    bat.add_argument("--epsilon", type=float, nargs="+", help="objective weights to plan "
                     "(default: the config's); the first is the one compared with engine taxi")
    bat.add_argument("--jobs", type=int, help="workers (default: all CPUs, local or cluster)")
    bat.add_argument("--address", help="join this Ray cluster (default: start a local Ray)")
    bat.add_argument("--out", default="batch_out", help="results folder (default: batch_out; "
                     "its results are replaced unless --resume)")
    bat.add_argument("--resume", action="store_true", help="skip movements already in --out")
    bat.add_argument("--pareto", action="store_true", help="also plan epsilon 0 and 1 (T and "
                     "C) and draw the time-fuel trade-off")
    tab = sub.add_parser("table2", help="the paper's Table II on the reference route")
    tab.add_argument("--json", help="write rows as JSON to FILE, or - for stdout")
    return p


def _write_csv(plan: Plan, target: str) -> None:
    cols = {**plan.grid.to_dict(), **plan.solution_dict()}
    try:
        with open(target, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            w.writerows(zip(*cols.values()))
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc.strerror})") from None


def _summary_lines(plan: Plan) -> list[str]:
    s = plan.summary
    temp = s["max_motor_temperature_c"]
    lines = [f"route: {plan.grid.s[-1]:,.0f} m, {s['n_points']} points, "
            f"{plan.cornering_model} model, epsilon {plan.epsilon:g}, heat limit "
            f"{plan.heat_limit if plan.heat_limit is not None else 'none'}",
            f"travel time {s['travel_time_s']:.1f} s, fuel {s['fuel_kg']:.3f} kg "
            f"(idle {s['fuel_idle_kg']:.3f}, drive {s['fuel_drive_kg']:.3f})",
            f"max speed {s['max_speed_mps']:.2f} m/s, max motor power "
            f"{s['max_motor_power_w'] / 1e3:.1f} kW, heat L/R {s['heat_left']:.4g} / "
            f"{s['heat_right']:.4g} N^2 m^2 s, max temperature L/R {temp['left']:.1f} / "
            f"{temp['right']:.1f} degC",
            f"solve {s['solve_time_s'] * 1e3:.0f} ms, route in to plan out "
            f"{s['wall_time_s'] * 1e3:.0f} ms"]
    deadline = plan.grid.deadline  # None: no deadline nodes
    if deadline is not None:
        lines += [f"deadline at s = {plan.grid.s[k]:,.0f} m: arrive by {deadline[k]:.1f} s, "
                  f"slack {slack:.1f} s" for k, slack in zip(plan.grid.deadline_nodes,
                                                             s.get("deadline_slack_s", []))]
    return lines


def cmd_plan(args: argparse.Namespace) -> int:
    """`taxi-plan plan`: plan one route, print its summary, write what was asked for."""
    params = load_params(args.config)
    overrides: dict[str, float | str] = {}
    if args.epsilon is not None:
        overrides["epsilon"] = args.epsilon
    if args.heat_limit is not None:
        overrides["heat_limit"] = args.heat_limit
    if args.cornering_model is not None:
        overrides["cornering_model"] = args.cornering_model
    for key, value in overrides.items():
        check_value("planner", key, value, "--")
    params = params.replace("planner", **overrides)
    start = None
    if (args.start_s, args.start_speed, args.start_acceleration) != (None, None, None):
        start = StartState(0.0 if args.start_s is None else args.start_s, args.start_speed,
                           args.start_acceleration)
    plan = plan_route(load_route(args.route), params, start, args.arrive_by)
    if args.json:
        write_json(plan.to_dict(), args.json)
    if args.csv:
        _write_csv(plan, args.csv)
    if args.plot:
        from .plotting import plot_plan

        plot_plan(plan, args.plot)
    out = sys.stderr if args.json == "-" else sys.stdout
    print("\n".join(_summary_lines(plan)), file=out)
    return 0


def cmd_table2(args: argparse.Namespace) -> int:
    """`taxi-plan table2`: the paper's Table II; exit code 3 unless every setup is optimal."""
    rows = table2()
    if args.json:
        write_json({"rows": rows}, args.json)
    out = sys.stderr if args.json == "-" else sys.stdout
    print("\n".join(format_table2(rows)), file=out)
    return 0 if all(r["status"] == "optimal" for r in rows) else 3


def cmd_compare(args: argparse.Namespace) -> int:
    """`taxi-plan compare-track`: a recorded track against time- and fuel-optimal plans."""
    params = load_params(args.config)
    if args.cornering_model is not None:
        params = params.replace("planner", cornering_model=args.cornering_model)
    track, grid, (s_rec, v_rec), rec, plans = compare(load_route(args.track), params)
    cols = {"recorded": rec, **{k: p.summary for k, p in plans.items()}}
    out = sys.stderr if args.json == "-" else sys.stdout
    cut = ("" if track.cut_at_s is None else
           f"; cut at the take-off roll, {track.cut_at_s:.0f} s after the first sample")
    if rec["pushback_left_out_m"]:
        cut += f"; {rec['pushback_left_out_m']:.0f} m before a reversal (pushback) left out"
    print(f"{args.track}: {grid.s[-1]:,.0f} m moving (raw ADS-B chord length "
          f"{track.raw_length:,.0f} m), {track.stopped_time:.0f} s standing still{cut}", file=out)
    print(f"{'':26}{'recorded':>12}{'time-opt':>12}{'fuel-opt':>12}", file=out)
    rows = [("moving time [s]", "travel_time_s", "{:.1f}"), ("APU fuel moving [kg]", "fuel_kg",
            "{:.3f}"), ("max motor power [kW]", "max_motor_power_w", "{:.1f}")]
    for label, key, fmt in rows:
        vals = [c[key] / (1e3 if "power" in key else 1) for c in cols.values()]
        print(f"{label:26}" + "".join(f"{fmt.format(v):>12}" for v in vals), file=out)
    print(f"recorded incl. standstill: {rec['total_time_s']:.1f} s, {rec['total_fuel_kg']:.3f} "
          f"kg (standstill {rec['stopped_time_s']:.0f} s at idle, {rec['stopped_fuel_kg']:.3f} "
          f"kg); recorded profile within the e-taxi limits: {rec['within_limits']}", file=out)
    if args.json:
        write_json({"recorded": rec, **{k: p.summary for k, p in plans.items()},
                     "grid": {"s": grid.s.tolist()},
                     "recorded_speed": np.interp(grid.s, s_rec, v_rec).tolist(),
                     **{f"{k}_speed": p.v.tolist() for k, p in plans.items()}}, args.json)
    if args.plot:
        from .plotting import plot_comparison

        plot_comparison(grid, s_rec, v_rec, plans, args.plot)
    return 0


def cmd_batch(args: argparse.Namespace) -> int:
    """`taxi-plan batch`: plan a day of movements (130 where interrupted: --resume goes on)."""
    from .batch import BatchOptions, run_batch, summary_lines

    opts = BatchOptions(args.movements, args.out, args.epsilon or [], args.config, args.jobs,
                        args.address, args.resume, args.pareto)
    try:
        summary = run_batch(opts, sys.stderr)
    except KeyboardInterrupt:
        print(f"error: interrupted; rows so far are in {args.out}, --resume goes on",
              file=sys.stderr)
        return 130
    print("\n".join(summary_lines(summary)))
    print(f"results in {args.out}: " + ", ".join(summary["files"]))
    return 0


def main(argv: list[str] | None = None) -> int:
    """The command line; returns the exit code (the module docstring's)."""
    try:
        args = _parser().parse_args(argv)
        commands = {"plan": cmd_plan, "table2": cmd_table2, "compare-track": cmd_compare,
                    "batch": cmd_batch}
        return commands[args.command](args)
    except Exception as exc:  # noqa: BLE001 - one line and an exit code, never a traceback
        return report(exc, sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
