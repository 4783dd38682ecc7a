"""A solver answer checked and made a plan: the exact limits, the residuals of eqs.
(23)-(25), the post-processing into a Plan, and verify, the independent checks that every
published plan passes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import VerificationError
from ..model import vehicle as model
from ..model.flyability import reversals, step_rates
from ..params import Params
from ..route.geometry import Grid
from ..route.operators import midpoints
from ..route.schedule import rest_nodes
from ..solve.problem import Solution
from .record import Plan

REL_TOL = 1e-4  # recomputed time / fuel / heat vs the solver's epigraph values
BOUND_TOL = 1e-5  # relative slack allowed on bounds
RESIDUAL_TOL = {"paper": 1e-6, "sideslip": 1e-4}  # of m g: eqs. (23)-(25), exact model
LIMIT_TOL = 1e-3  # relative: temperature (of its rise), steering and jerk limits, exactly
# kg: drive fuel recomputed vs the solver's, absolutely, for a plan that hardly drives (a
# replan that coasts to the end: 1e-8 kg against 2e-8 kg from the epigraph's tolerance)
DRIVE_FUEL_ATOL = 1e-6


def exact_limits(grid: Grid, params: Params, sol: Solution, slip: model.Sideslip) -> dict:
    """The flyability quantities of a solution, recomputed with the exact equations: motor
    temperatures by eq. (13) at the nodes (degC), steering angle by eq. (4) per interval
    (rad), steering rate (rad/s) and jerk (m/s^3) between intervals (flyability.step_rates)."""
    v = np.sqrt(np.maximum(sol.b, 0.0))
    dt = model.interval_times(grid.s, v)
    kappa = model.interval_curvature(grid.s, grid.curvature)[0]
    delta = model.steering_angle(sol.nose_force, kappa, slip, params.aircraft)
    return {"temperature": np.maximum(model.temperature(sol.torque_l, dt, params.motor),
                                      model.temperature(sol.torque_r, dt, params.motor)),
            "steering_angle": delta, "steering_rate": step_rates(delta, dt),
            "jerk": step_rates(sol.a, dt)}


def limit_problems(q: dict, params: Params) -> list[str]:
    """Which flyability limits the exact quantities q (exact_limits) break, as text."""
    ac, mo, pl = params.aircraft, params.motor, params.planner
    out = []
    rise = mo.temperature_max - mo.ambient_temperature
    if pl.thermal_limit == "temperature" and (
            q["temperature"].max() > mo.temperature_max + LIMIT_TOL * rise):
        out.append(f"motor temperature {q['temperature'].max():.2f} degC > "
                   f"{mo.temperature_max:g} degC (eq. 13)")
    for key, bound, unit in (("steering_angle", ac.steering_angle_max, "rad"),
                             ("steering_rate", ac.steering_rate_max, "rad/s"),
                             ("jerk", pl.jerk_max, "m/s^3")):
        worst = float(np.abs(q[key]).max(initial=0.0))
        if bound is not None and worst > bound * (1 + LIMIT_TOL):
            out.append(f"{key.replace('_', ' ')} {worst:.4g} {unit} > {bound:.4g} {unit}")
    return out


def interval_residuals(grid: Grid, a, b, torque_l, torque_r, nose_force,
                       slip: model.Sideslip, params: Params) -> np.ndarray:
    """Residuals of eqs. (23)-(25) at the interval midpoints for efforts and accelerations per
    interval and node speeds b, as fractions of m g (and of m g b_f for the yaw equation)."""
    ac = params.aircraft
    kappa, kappa_rate = model.interval_curvature(grid.s, grid.curvature)
    res = model.dynamics_residuals(a, midpoints(b), torque_l, torque_r, nose_force,
                                   kappa, kappa_rate, slip, ac)
    weight = ac.mass * ac.gravity
    return res / np.array([weight, weight, weight * ac.nose_gear_x])[:, None]


def dynamics_error(grid: Grid, sol: Solution, slip: model.Sideslip, params: Params) -> float:
    """Largest residual of eqs. (23)-(25) with the exact model (interval_residuals)."""
    return float(np.max(np.abs(interval_residuals(
        grid, sol.a, sol.b, sol.torque_l, sol.torque_r, sol.nose_force, slip, params))))


def _held(x: np.ndarray) -> np.ndarray:
    """Interval values as one entry per grid point (the last repeats the last interval's)."""
    return np.append(x, x[-1])


def _node_rates(x: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """step_rates at the interior nodes, 0 at the first and last node."""
    return np.concatenate([[0.0], step_rates(x, dt), [0.0]])


def post_process(grid: Grid, params: Params, slip: model.Sideslip, sol: Solution) -> Plan:
    """The plan of a solver answer: node times and speeds, the held efforts, the exact
    powers, fuel flow (14), temperatures (13), steering (4), and the summary."""
    ac, mo, apu, pl = params.aircraft, params.motor, params.apu, params.planner
    v = np.sqrt(np.maximum(sol.b, 0.0))
    v[rest_nodes(grid, params.planner)] = 0.0  # b = 0 there to the solver's tolerance
    dt = model.interval_times(grid.s, v)
    t = np.concatenate([[0.0], np.cumsum(dt)]) + grid.waited()
    kappa = model.interval_curvature(grid.s, grid.curvature)[0]
    f_l, f_r = model.main_gear_forces(kappa, slip, ac)
    delta = model.steering_angle(sol.nose_force, kappa, slip, ac)
    # the powers of a held torque peak at one end of its interval (the larger |P|)
    ends = [model.wheel_powers(sol.torque_l, sol.torque_r, vv, kk, ac)
            for vv, kk in ((v[:-1], grid.curvature[:-1]), (v[1:], grid.curvature[1:]))]
    p_l, p_r = (np.where(np.abs(e0) >= np.abs(e1), e0, e1) for e0, e1 in zip(*ends))
    # the interval's mean fuel flow: eq. (14) at the mean speed ds / dt
    flow = model.fuel_flow(sol.torque_l, sol.torque_r, grid.ds / dt, ac, apu)
    temp_l = model.temperature(sol.torque_l, dt, mo)
    temp_r = model.temperature(sol.torque_r, dt, mo)
    travel = float(t[-1])
    fuel_idle = apu.idle_fuel_flow * travel
    # drive fuel exactly as eq. (32) for held torques: c_1 / R_R * sum of T^+ ds
    tplus = np.maximum(sol.torque_l, 0) + np.maximum(sol.torque_r, 0)
    fuel_drive = float(apu.fuel_per_watt / ac.wheel_radius * np.sum(grid.ds * tplus))
    beta = sol.beta if sol.beta is not None else np.zeros(grid.n_points)
    rate = _node_rates(delta, dt)
    summary: dict[str, Any] = {
        "travel_time_s": travel, "fuel_kg": fuel_idle + fuel_drive, "fuel_idle_kg": fuel_idle,
        "fuel_drive_kg": fuel_drive,
        "heat_left": model.heat_integral(sol.torque_l, dt),
        "heat_right": model.heat_integral(sol.torque_r, dt),
        "max_motor_power_w": float(max(np.abs(p_l).max(), np.abs(p_r).max())),
        "max_speed_mps": float(v.max()),
        "max_motor_temperature_c": {"left": float(temp_l.max()), "right": float(temp_r.max())},
        "max_steering_angle_deg": float(np.rad2deg(np.abs(delta).max())),
        "max_steering_rate_deg_s": float(np.rad2deg(np.abs(rate).max())),
        "max_jerk_mps3": float(np.abs(_node_rates(sol.a, dt)).max()),
        "reversals": {"nose_gear_force": reversals(sol.nose_force, ac.nose_force_max),
                      "differential_torque": reversals(sol.torque_r - sol.torque_l,
                                                       mo.torque_max)},
        "n_points": int(grid.n_points),
    }
    if grid.deadline is not None:
        summary["deadline_slack_s"] = [float(grid.deadline[k] - t[k])
                                       for k in grid.deadline_nodes]
    if grid.dwell is not None:
        summary["dwell_total_s"] = float(grid.dwell.sum())
    if grid.deadline is not None and pl.epsilon < 1:
        # the APU idles while the aircraft waits at the last deadline for its slot
        summary["idle_fuel_waiting_kg"] = apu.idle_fuel_flow * summary["deadline_slack_s"][-1]
    return Plan(
        grid=grid, params=params, epsilon=pl.epsilon, heat_limit=pl.heat_limit,
        cornering_model=pl.cornering_model, t=t, v=v, a=_held(sol.a),
        torque_left=_held(sol.torque_l), torque_right=_held(sol.torque_r),
        nose_gear_force=_held(sol.nose_force), main_gear_force_left=_held(f_l),
        main_gear_force_right=_held(f_r), steering_angle=_held(delta),
        steering_rate=rate, power_left=_held(p_l), power_right=_held(p_r),
        fuel_flow=_held(flow), temperature_left=temp_l, temperature_right=temp_r,
        sideslip=beta, slip=slip, summary=summary)


def _close(a: float, b: float, rel: float = REL_TOL) -> bool:
    return abs(a - b) <= rel * max(abs(a), abs(b), 1e-12)


def bounded_nose_forces(plan: Plan) -> np.ndarray:
    """N: the nose-gear forces the bound holds for (conic.build): with the free sideslip the
    held force per interval; with a prescribed one, (2, n - 1), the force each interval needs
    at its start's and its end's speed, the held force plus eq. (24)'s slope in b at the
    interval's curvature and sideslip times b there less b at the midpoint."""
    if plan.cornering_model == "sideslip":
        return plan.held("nose_gear_force")
    g, b = plan.grid, plan.v**2
    kappa, kappa_rate = model.interval_curvature(g.s, g.curvature)
    slope = model.effort_map(kappa, kappa_rate, plan.slip, plan.params.aircraft).B[:, 2]
    held = plan.held("nose_gear_force")
    return np.stack([held + slope * (end - midpoints(b)) for end in (b[:-1], b[1:])])


def verify(plan: Plan, sol: Solution, start_acceleration: float | None = None) -> None:
    """Independent checks of a solver answer; raises VerificationError on any failure."""
    g, p = plan.grid, plan.params
    ac, mo, s = p.aircraft, p.motor, plan.summary
    problems = []
    due = g.deadline_nodes
    if g.deadline is not None and due.size and np.any(
            plan.t[due] > g.deadline[due] * (1 + REL_TOL)):
        k = due[np.argmax(plan.t[due] - g.deadline[due])]
        problems.append(f"arrival {plan.t[k]:.3f} s at s = {g.s[k]:,.1f} m after its "
                        f"deadline {g.deadline[k]:.3f} s")
    if g.stops.size and np.abs(sol.b[g.stops]).max() > 1e-6 * g.speed_limit.max() ** 2:
        problems.append("the solver's speed is not zero at a hold-short stop")
    jerk = p.planner.jerk_max
    if start_acceleration is not None and jerk is not None and abs(
            plan.a[0] - start_acceleration) > jerk * (plan.t[1] - plan.t[0]) / 2 * (1 + LIMIT_TOL):
        problems.append(f"first acceleration {plan.a[0]:.4g} m/s^2 beyond the jerk limit of "
                        f"the start state's {start_acceleration:.4g} m/s^2")
    if not _close(s["travel_time_s"], sol.travel_time):
        problems.append(f"time {s['travel_time_s']:.4f} s vs solver {sol.travel_time:.4f} s")
    if plan.epsilon < 1 and not _close(s["fuel_drive_kg"], sol.drive_fuel, 1e-3) and abs(
            s["fuel_drive_kg"] - sol.drive_fuel) > DRIVE_FUEL_ATOL:
        problems.append(f"drive fuel {s['fuel_drive_kg']:.5f} vs solver {sol.drive_fuel:.5f} kg")
    if plan.heat_limit is not None:
        for side, solver_heat in zip(("left", "right"), sol.heat):
            mine = s[f"heat_{side}"]
            if not _close(mine, solver_heat, 1e-3) and mine > solver_heat:
                problems.append(f"heat {side} {mine:.4g} vs solver {solver_heat:.4g}")
            if mine > plan.heat_limit * (1 + 1e-3):
                problems.append(f"heat {side} {mine:.4g} exceeds limit {plan.heat_limit:.4g}")
    tl, tr, a = plan.held("torque_left"), plan.held("torque_right"), plan.held("a")
    # eqs. (23)-(25) at the interval midpoints, with the plan's own held efforts
    res = interval_residuals(g, a, plan.v**2, tl, tr, plan.held("nose_gear_force"),
                             plan.slip, p)
    worst = np.abs(res).max(axis=1)
    for k, eq in enumerate((23, 24, 25)):
        if worst[k] > RESIDUAL_TOL[p.planner.cornering_model]:
            problems.append(f"eq. ({eq}) residual {worst[k]:.2e} of m g")
    # eq. (18): the held acceleration takes each interval from v_i to v_i+1
    step = np.diff(plan.v**2) - 2 * g.ds * a
    if np.abs(step).max() > 1e-6 * g.speed_limit.max() ** 2:
        problems.append(f"eq. (18) residual {np.abs(step).max():.2e} m^2/s^2")
    # bounds at both ends of every interval (a held torque meets both ends' speeds)
    tq = np.maximum(np.abs(tl), np.abs(tr))
    if np.any(tq > mo.torque_max * (1 + BOUND_TOL)):
        problems.append("torque bound (11) violated")
    line = mo.torque_max - mo.power_slope * (plan.v**2 - mo.power_knee)
    if p.planner.power_model == "line" and np.any(
            tq > np.minimum(line[:-1], line[1:]) + mo.torque_max * BOUND_TOL):
        problems.append("power line (28) violated")
    if p.planner.power_model == "exact":
        power = np.maximum(np.abs(plan.power_left), np.abs(plan.power_right))
        if power.max() > mo.power_max * (1 + 1e-4):
            problems.append(f"power bound (12) violated: {power.max() / 1e3:.1f} kW")
    if np.any(np.abs(bounded_nose_forces(plan)) > ac.nose_force_max * (1 + BOUND_TOL)):
        problems.append("nose-gear force bound violated")
    if np.any(plan.v > g.speed_limit * (1 + BOUND_TOL)):
        problems.append("speed limit (34) violated")
    dt = np.diff(plan.t) - g.dwell[:-1] if g.dwell is not None else np.diff(plan.t)
    problems += limit_problems(
        {"temperature": np.maximum(plan.temperature_left, plan.temperature_right),
         "steering_angle": plan.steering_angle,
         "steering_rate": step_rates(plan.held("steering_angle"), dt),
         "jerk": step_rates(a, dt)}, p)
    if problems:
        raise VerificationError("solver answer failed verification: " + "; ".join(problems))


