"""Table II of the paper: setups T, C, HT and HC on the reference route.

Table II pins the paper's cornering model (zero sideslip) and its power line (28). What the
paper leaves open was fitted to all eight of its numbers at once (benchmarks/fit_table2.py;
docs/calibration.md): the reference route's straights, the rolling coefficient,
the straights' speed limit of the paper's route and the heat budget E_h,max of HT and HC.
The last three belong to this setup, not to the global defaults.
"""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleError
from ..params import Params
from ..plan import Plan, plan_route
from ..route.load import RouteInput, load_route

HEAT_LIMIT_HT = 1.258e10  # N^2 m^2 s per motor, eq. (29): fitted (docs/calibration.md)
SPEED_LIMIT_STRAIGHT = 10.29  # m/s (20 kt): the speed-limit vector of the paper's route
ROLLING_COEFFICIENT = 0.02  # mu_R of the paper's aircraft and surface: fitted (docs/calibration.md)

# name, epsilon, heat limit, the paper's (time s, fuel kg)
SETUPS = (
    ("T", 1.0, None, (621.3, 17.9)),
    ("C", 0.0, None, (626.1, 17.8)),
    ("HT", 1.0, HEAT_LIMIT_HT, (654.3, 18.3)),
    ("HC", 0.0, HEAT_LIMIT_HT, (655.9, 18.2)),
)


def paper_setup(params: Params) -> Params:
    """The paper's problem (33): zero sideslip, and none of the flyability limits it does not
    have (temperature (13), steering angle and rate, jerk)."""
    return params.replace("planner", cornering_model="paper", thermal_limit="none",
                          jerk_max=None).replace("aircraft", steering_angle_max=None,
                                                 steering_rate_max=None)


def table2_params(params: Params | None = None, speed_limit: float = SPEED_LIMIT_STRAIGHT,
                  rolling_coefficient: float = ROLLING_COEFFICIENT) -> Params:
    """The Table II setup: the paper's zero-sideslip cornering and power line (28), the
    paper route's straight speed limit (m/s), the fitted rolling coefficient, and the line
    (28) as the secant from (b_P, T_max) to P_max at that speed (model notes 7)."""
    params = paper_setup(params or Params()).replace("aircraft",
                                                     rolling_coefficient=rolling_coefficient)
    ac, mo = params.aircraft, params.motor
    knee = (mo.power_max * ac.wheel_radius / mo.torque_max) ** 2
    top = mo.power_max * ac.wheel_radius / speed_limit
    slope = max((mo.torque_max - top) / (speed_limit**2 - knee), 0.0)
    return (params.replace("planner", cornering_model="paper", power_model="line",
                           speed_limit_straight=speed_limit)
            .replace("motor", power_knee=knee, power_slope=slope))


def fuel_breakdown(plan: Plan) -> dict[str, float]:
    """Where the fuel goes, in kg and MJ (eq. 32 split by what the motor work does).

    With F = (T_l + T_r) / R_R and the driving part F+ = (T_l^+ + T_r^+) / R_R, the drive
    work integral of F+ ds splits into rolling work (min(F, F_r) where F > 0), acceleration
    work (F - F_r where F > F_r) and differential torque (F+ - max(F, 0): one motor drives
    while the other brakes). Not paid for: braking loss (-F where F < 0, kinetic energy the
    motors dissipate) and coasting (the rolling work that kinetic energy covers).
    """
    p, g = plan.params, plan.grid
    ac, apu = p.aircraft, p.apu
    w = g.ds  # the torques are held over each interval
    tl, tr = plan.held("torque_left"), plan.held("torque_right")
    net = (tl + tr) / ac.wheel_radius
    paid = (np.maximum(tl, 0) + np.maximum(tr, 0)) / ac.wheel_radius
    fr = ac.rolling_resistance
    rolling = float(w @ np.clip(net, 0.0, fr))
    accel = float(w @ np.maximum(net - fr, 0.0))
    differential = float(w @ (paid - np.maximum(net, 0.0)))
    braking = float(w @ np.maximum(-net, 0.0))
    coasting = float(fr * g.s[-1] - rolling)
    idle = apu.idle_fuel_flow * plan.summary["travel_time_s"]
    c1 = apu.fuel_per_watt
    return {"idle_kg": idle, "rolling_kg": c1 * rolling, "acceleration_kg": c1 * accel,
            "differential_kg": c1 * differential, "rolling_mj": rolling / 1e6,
            "acceleration_mj": accel / 1e6, "differential_mj": differential / 1e6,
            "braking_loss_mj": braking / 1e6, "coasting_mj": coasting / 1e6}


def table2(params: Params | None = None, route: RouteInput | None = None,
           heat_limit: float = HEAT_LIMIT_HT, keep_plans: bool = False) -> list[dict]:
    """One row per setup: planned time and fuel beside the paper's, the deviation in % and
    the fuel breakdown. params defaults to table2_params(); route to the reference route.
    keep_plans adds each Plan under "plan" (not JSON-serialisable)."""
    params = params or table2_params()
    route = route or load_route("reference")
    rows = []
    for name, eps, heat, (paper_t, paper_f) in SETUPS:
        heat = None if heat is None else heat_limit
        row = {"name": name, "epsilon": eps, "heat_limit": heat,
               "paper_travel_time_s": paper_t, "paper_fuel_kg": paper_f}
        try:
            plan = plan_route(route, params.replace("planner", epsilon=eps, heat_limit=heat))
        except InfeasibleError as exc:
            rows.append({**row, "status": str(exc), "travel_time_s": None, "fuel_kg": None})
            continue
        t, f = plan.summary["travel_time_s"], plan.summary["fuel_kg"]
        rows.append({**row, "status": "optimal", "travel_time_s": t, "fuel_kg": f,
                     "travel_time_deviation_pct": 100 * (t / paper_t - 1),
                     "fuel_deviation_pct": 100 * (f / paper_f - 1),
                     "max_speed_mps": plan.summary["max_speed_mps"],
                     "breakdown": fuel_breakdown(plan),
                     **({"plan": plan} if keep_plans else {})})
    return rows


def format_table2(rows: list[dict]) -> list[str]:
    """Text table: ours beside the paper's with the deviation, then the fuel breakdown."""
    lines = [f"{'setup':6}{'eps':>4}{'E_h,max':>11}{'time [s]':>10}{'paper':>8}{'dev':>8}"
             f"{'fuel [kg]':>11}{'paper':>7}{'dev':>8}"]
    for r in rows:
        heat = "inf" if r["heat_limit"] is None else f"{r['heat_limit']:.4g}"
        if r["travel_time_s"] is None:
            lines.append(f"{r['name']:6}{r['epsilon']:>4g}{heat:>11}  {r['status']}")
            continue
        lines.append(f"{r['name']:6}{r['epsilon']:>4g}{heat:>11}{r['travel_time_s']:>10.1f}"
                     f"{r['paper_travel_time_s']:>8.1f}{r['travel_time_deviation_pct']:>+7.2f}%"
                     f"{r['fuel_kg']:>11.3f}{r['paper_fuel_kg']:>7.1f}"
                     f"{r['fuel_deviation_pct']:>+7.2f}%")
    lines.append("fuel [kg] = idle + rolling + acceleration + differential; "
                 "not paid [MJ]: braking loss, coasting")
    for r in rows:
        b = r.get("breakdown")
        if b:
            lines.append(f"{r['name']:6}{b['idle_kg']:7.3f} +{b['rolling_kg']:6.3f} +"
                         f"{b['acceleration_kg']:6.3f} +{b['differential_kg']:6.3f}   "
                         f"braking {b['braking_loss_mj']:5.1f}  coasting "
                         f"{b['coasting_mj']:5.1f}")
    return lines
