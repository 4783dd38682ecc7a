"""`taxi-plan`: plan a route or reproduce Table II from the command line.

Exit codes: 0 success, 2 bad input (one line on stderr), 3 valid but infeasible route.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys

from .errors import InfeasibleError, InputError, VerificationError
from .params import CORNERING_MODELS, check_value, load_params
from .plan import Plan, plan_route
from .routes import load_route
from .table2 import table2


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, as for every other bad input
        raise InputError(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="taxi-plan", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    plan = sub.add_parser("plan", help="plan one route")
    plan.add_argument("route", help="reference, a .csv (x,y in m) or a .geojson (lon/lat)")
    plan.add_argument("--config", help="ROS 2 params file (default: built-in parameters)")
    plan.add_argument("--epsilon", type=float, help="objective weight, 1 = time, 0 = fuel")
    plan.add_argument("--heat-limit", type=float, help="heat budget E_h,max in N^2 m^2 s")
    plan.add_argument("--cornering-model", choices=CORNERING_MODELS)
    plan.add_argument("--json", help="write the plan JSON to FILE, or - for stdout")
    plan.add_argument("--csv", help="write per-point arrays to FILE")
    plan.add_argument("--plot", help="write a figure (PNG) to FILE")
    tab = sub.add_parser("table2", help="the paper's Table II on the reference route")
    tab.add_argument("--json", help="write rows as JSON to FILE, or - for stdout")
    return p


def _write_json(data: dict, target: str) -> None:
    text = json.dumps(data, indent=1)
    if target == "-":
        print(text)
        return
    try:
        with open(target, "w") as fh:
            fh.write(text)
    except OSError as exc:
        raise InputError(f"{target}: cannot write ({exc.strerror})") from None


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
    return [f"route: {plan.grid.s[-1]:,.0f} m, {s['n_points']} points, "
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


def cmd_plan(args) -> int:
    params = load_params(args.config)
    overrides = {}
    if args.epsilon is not None:
        overrides["epsilon"] = args.epsilon
    if args.heat_limit is not None:
        overrides["heat_limit"] = args.heat_limit
    if args.cornering_model is not None:
        overrides["cornering_model"] = args.cornering_model
    for key, value in overrides.items():
        check_value("planner", key, value, "--")
    params = params.replace("planner", **overrides)
    plan = plan_route(load_route(args.route), params)
    if args.json:
        _write_json(plan.to_dict(), args.json)
    if args.csv:
        _write_csv(plan, args.csv)
    if args.plot:
        from .plotting import plot_plan

        plot_plan(plan, args.plot)
    out = sys.stderr if args.json == "-" else sys.stdout
    print("\n".join(_summary_lines(plan)), file=out)
    return 0


def cmd_table2(args) -> int:
    rows = table2()
    if args.json:
        _write_json({"rows": rows}, args.json)
    out = sys.stderr if args.json == "-" else sys.stdout
    print(f"{'setup':6}{'eps':>5}{'E_h,max':>12}{'time [s]':>10}{'paper':>8}"
          f"{'fuel [kg]':>11}{'paper':>7}", file=out)
    for r in rows:
        heat = "inf" if r["heat_limit"] is None else f"{r['heat_limit']:.4g}"
        t = "-" if r["travel_time_s"] is None else f"{r['travel_time_s']:.1f}"
        f = "-" if r["fuel_kg"] is None else f"{r['fuel_kg']:.2f}"
        print(f"{r['name']:6}{r['epsilon']:>5g}{heat:>12}{t:>10}{r['paper_travel_time_s']:>8}"
              f"{f:>11}{r['paper_fuel_kg']:>7}", file=out)
    return 0 if all(r["status"] == "optimal" for r in rows) else 3


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
        return cmd_plan(args) if args.command == "plan" else cmd_table2(args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except InfeasibleError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except VerificationError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 4


if __name__ == "__main__":
    sys.exit(main())
