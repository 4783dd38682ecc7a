"""Plan every real route with `taxi-plan plan FILE --json` and recheck each plan from its JSON.

Routes: every `.geojson` in ../shared/data/routes and ../shared/data/routes_osm, default
parameters, exactly as a user runs the CLI (one process per route). The recheck reads only the
plan JSON (`grid`, `solution`, `parameters`) and the paper; it imports nothing from
taxi_planner, so it is independent of the code it checks. The efforts, the acceleration and
the steering angle are held from node i to node i+1 (docs/method.md, the plan JSON):

- time: dt_i = 2 ds_i / (v_i + v_i+1), and v_i+1^2 - v_i^2 = 2 a_i ds_i (eq. 18);
- motor temperature, eq. (13) d theta/dt = k_h T^2 - k_c (theta - theta_amb), solved exactly
  over each interval with its held torque, from motor.initial_temperature (null: ambient);
- steering angle, eq. (4) with a linear nose tyre, solved for delta from F_yf, the sideslip
  beta and the curvature at each interval's middle (beta' over the interval);
- steering rate and jerk: the steps between neighbouring intervals over the time between
  their middles;
- torque, power (12) at both ends' wheel speeds (1 -/+ a kappa) v / R_R, nose-gear force;
- zig-zag: a sign flip of consecutive steps of F_yf or T_r - T_l, both above 10 % of the
  bound (F_yf,max, T_max).

A limit holds if the recomputed value is within it to REL_TOL of the bound (the temperature:
of its rise over ambient), the tolerance the planner's own verification uses. The plan's own
summary (convex solves, travel time, fuel, wall time) is recorded beside, not checked.
Run: `.venv/bin/python benchmarks/recheck_plans.py [--jobs 2] [--out FILE.json]
[--compare BEFORE.json]`; --compare sets each plan's time and fuel beside an earlier run's
records of the same routes (a refactoring must leave them equal to 1e-6, relative).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from machine import describe

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
REL_TOL = 1e-3
REPORTED = ("iterations", "travel_time_s", "fuel_kg", "wall_time_s", "prepare_time_s",
            "solve_time_s")
REVERSAL_SHARE = 0.1


def reversals(x: np.ndarray, bound: float) -> int:
    step = np.diff(x)
    big = np.abs(step) > REVERSAL_SHARE * bound
    return int(np.sum((step[:-1] * step[1:] < 0) & big[:-1] & big[1:]))


def steering(force, beta, dbeta, kappa, ac) -> np.ndarray:
    """delta from eq. (4): delta - F_yf / (c_f cos delta) = atan((sin b + b_f (k - b')) / cos b)."""
    phi = np.arctan((np.sin(beta) + ac["nose_gear_x"] * (kappa - dbeta)) / np.cos(beta))
    delta = phi + force / ac["nose_cornering_stiffness"]
    for _ in range(100):
        delta = phi + force / (ac["nose_cornering_stiffness"] * np.cos(delta))
    return delta


def recheck(plan: dict) -> dict:
    """Exact-model quantities of one plan JSON and the limits they break."""
    g, sol, p = plan["grid"], plan["solution"], plan["parameters"]
    ac, mo, pl = p["aircraft"], p["motor"], p["planner"]
    s, kappa = np.asarray(g["s"]), np.asarray(g["curvature"])
    v, beta = np.asarray(sol["v"]), np.asarray(sol["sideslip"])
    held = {k: np.asarray(sol[k])[:-1] for k in ("a", "torque_left", "torque_right",
                                                   "nose_gear_force", "steering_angle")}
    ds = np.diff(s)
    dt = 2 * ds / (v[:-1] + v[1:])
    out = {"time_error_s": float(abs(dt.sum() - sol["t"][-1])),
           "b_residual": float(np.abs(np.diff(v**2) - 2 * held["a"] * ds).max())}
    amb = mo["ambient_temperature"]
    start = amb if mo["initial_temperature"] is None else mo["initial_temperature"]
    decay = np.exp(-mo["cooling_coefficient"] * dt)
    hottest = start
    for key in ("torque_left", "torque_right"):  # eq. (13), exact per interval
        theta, rise = start, mo["heat_coefficient"] * held[key] ** 2 / mo["cooling_coefficient"]
        for d, r in zip(decay, rise):
            theta = amb + (theta - amb) * d + r * (1 - d)
            hottest = max(hottest, theta)
    out["max_temp_c"] = hottest
    mid_beta = 0.5 * (beta[:-1] + beta[1:])
    delta = steering(held["nose_gear_force"], mid_beta, np.diff(beta) / ds,
                     0.5 * (kappa[:-1] + kappa[1:]), ac)
    out["steering_mismatch_rad"] = float(np.abs(delta - held["steering_angle"]).max())
    between = 0.5 * (dt[:-1] + dt[1:])
    out["max_steer_deg"] = float(np.degrees(np.abs(delta).max()))
    out["max_steer_rate_deg_s"] = float(np.degrees(np.abs(np.diff(delta) / between).max()))
    out["max_jerk"] = float(np.abs(np.diff(held["a"]) / between).max())
    torque = np.abs(np.stack([held["torque_left"], held["torque_right"]]))
    wheel = np.stack([1 - ac["half_track"] * kappa, 1 + ac["half_track"] * kappa])
    omega = np.maximum(wheel[:, :-1] * v[:-1], wheel[:, 1:] * v[1:]) / ac["wheel_radius"]
    out["max_torque_nm"] = float(torque.max())
    out["max_power_w"] = float((torque * omega).max())
    out["max_nose_force_n"] = float(np.abs(held["nose_gear_force"]).max())
    out["reversals"] = (reversals(held["nose_gear_force"], ac["nose_force_max"]),
                        reversals(held["torque_right"] - held["torque_left"], mo["torque_max"]))
    checks = {
        "temperature": hottest - amb <= (mo["temperature_max"] - amb) * (1 + REL_TOL),
        "steering angle": out["max_steer_deg"] <= np.degrees(ac["steering_angle_max"])
        * (1 + REL_TOL),
        "steering rate": out["max_steer_rate_deg_s"] <= np.degrees(ac["steering_rate_max"])
        * (1 + REL_TOL),
        "jerk": out["max_jerk"] <= pl["jerk_max"] * (1 + REL_TOL),
        "torque": out["max_torque_nm"] <= mo["torque_max"] * (1 + REL_TOL),
        "power": out["max_power_w"] <= mo["power_max"] * (1 + REL_TOL),
        "nose-gear force": out["max_nose_force_n"] <= ac["nose_force_max"] * (1 + REL_TOL),
        "zig-zag": out["reversals"] == (0, 0),
    }
    out["broken"] = [name for name, ok in checks.items() if not ok]
    return out


def run_one(route: Path, workdir: Path) -> dict:
    target = workdir / f"{route.parent.name}_{route.stem}.json"
    proc = subprocess.run([sys.executable, "-m", "taxi_planner.apps.cli", "plan", str(route),
                           "--json", str(target)], capture_output=True, text=True)
    rec = {"route": f"{route.parent.name}/{route.stem}", "exit": proc.returncode}
    if proc.returncode == 0:
        plan = json.loads(target.read_text())
        rec.update(recheck(plan))
        # reported, not checked: the planner's own account of the plan and its cost
        rec.update({key: plan["summary"].get(key) for key in REPORTED})
    else:
        lines = proc.stderr.strip().splitlines()
        rec["error"] = lines[-1] if lines else f"exit {proc.returncode}"
    return rec


COMPARED = ("travel_time_s", "fuel_kg")
SAME = 1e-6  # relative: a plan's time and fuel are unchanged within this


def compare(records: list[dict], before: list[dict]) -> None:
    """Prints how each plan's time and fuel (COMPARED) differ from the earlier records of the
    same route, and every route whose outcome changed."""
    earlier = {r["route"]: r for r in before}
    worst, changed = dict.fromkeys(COMPARED, 0.0), []
    for r in records:
        old = earlier.get(r["route"])
        if old is None or ("error" in old) != ("error" in r):
            changed.append(f"{r['route']}: {'new' if old is None else 'outcome changed'}")
            continue
        if "error" in r:
            continue
        for key in COMPARED:
            rel = abs(r[key] - old[key]) / max(abs(old[key]), 1e-12)
            worst[key] = max(worst[key], rel)
            if rel > SAME:
                changed.append(f"{r['route']}: {key} {old[key]:.9g} -> {r[key]:.9g}")
    print("against the earlier records: largest relative change "
          + ", ".join(f"{k} {v:.2e}" for k, v in worst.items())
          + f"; {len(changed)} routes beyond {SAME:g} or changed")
    for line in changed:
        print(f"- {line}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", help="write the records to this JSON file")
    ap.add_argument("--compare", help="an earlier run's --out file to set the plans beside")
    args = ap.parse_args()
    routes = [r for d in ("routes", "routes_osm") for r in sorted((DATA / d).glob("*.geojson"))]
    if not routes:
        sys.exit(f"no routes under {DATA}")
    print(f"machine: {describe()}, {len(routes)} routes, {args.jobs} at a time")
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        records = list(pool.map(lambda r: run_one(r, Path(tmp)), routes))
    for r in records:
        if "error" in r:
            print(f"- {r['route']}: exit {r['exit']}: {r['error']}")
        elif r["broken"]:
            print(f"- {r['route']}: plans, breaks {', '.join(r['broken'])}")
    planned = [r for r in records if "error" not in r]
    flyable = [r for r in planned if not r["broken"]]
    print(f"\n{len(planned)} of {len(records)} plan; {len(flyable)} flyable on the recheck; "
          f"{len(records) - len(planned)} fail: "
          + (", ".join(f"exit {k}: {n}" for k, n in Counter(
              r["exit"] for r in records if "error" in r).items()) or "none"))
    if planned:
        for key in ("max_temp_c", "max_steer_deg", "max_steer_rate_deg_s", "max_jerk",
                    "steering_mismatch_rad", "time_error_s", "b_residual"):
            vals = np.array([r[key] for r in planned])
            print(f"{key}: min {vals.min():.4g}, median {np.median(vals):.4g}, "
                  f"max {vals.max():.4g}")
        solves = np.array([r["iterations"] for r in planned])
        print(f"convex solves per plan: total {solves.sum()}, median {np.median(solves):g}, "
              f"max {solves.max()}")
    if args.out:
        Path(args.out).write_text(json.dumps(records, indent=1))
    if args.compare:
        compare(records, json.loads(Path(args.compare).read_text()))


if __name__ == "__main__":
    main()
