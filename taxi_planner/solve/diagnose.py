"""Why a route is infeasible: where along it, and which limit.

An interval is steadily flyable if some speed up to its limit (the lower of its ends')
satisfies every actuator bound with a = 0. The interval whose best speed still violates a
bound most is reported by its midpoint, with the effort needed there. Routes that pass
that test fail on dynamics or the heat budget. A heat budget is checked first: if the
problem solves without it, the budget is the reason.
"""

from __future__ import annotations

import numpy as np

from ..model.flyability import step_rates
from ..model.vehicle import (
    EffortMap,
    Sideslip,
    heat_integral,
    interval_curvature,
    interval_times,
    power_torque_limit,
    steering_angle,
    temperature,
)
from ..params import Params
from ..route.geometry import Grid
from .backends import solve
from .problem import BETA_MAX, Request, Solution

N_SPEEDS = 200
NO_SLACK = 1e-6  # elastic slack (units of the bounds) that counts as none


def power_cap(b: np.ndarray, kappa: np.ndarray, params: Params) -> np.ndarray:
    """Torque allowed by the power model at b (n_intervals, n_speeds) and the intervals'
    curvature kappa, in N m."""
    mo, ac = params.motor, params.aircraft
    if params.planner.power_model == "line":
        return mo.torque_max - mo.power_slope * (b - mo.power_knee)  # eq. (28)
    return power_torque_limit(b, kappa[:, None], ac, mo)  # eq. (12)


def steady_violations(kappa: np.ndarray, effort: EffortMap, params: Params,
                      b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised violations (>0 is violated) for torque, power line, nose force.

    b has shape (n_intervals, n_speeds); returns an array (3, n_intervals, n_speeds) and the
    efforts (n_intervals, n_speeds, 3) at a = 0.
    """
    mo, ac = params.motor, params.aircraft
    eff = effort.B[:, None, :] * b[..., None] + effort.C[:, None, :]
    torque = np.maximum(np.abs(eff[..., 0]), np.abs(eff[..., 1]))
    line = power_cap(b, kappa, params)
    viol = np.stack([torque / mo.torque_max - 1, (torque - line) / mo.torque_max,
                     np.abs(eff[..., 2]) / ac.nose_force_max - 1])
    return viol, eff


def steady_infeasibility(grid: Grid, effort: EffortMap, params: Params) -> str | None:
    """A one-line diagnosis if some interval cannot be held at any steady speed, else None."""
    mo, ac = params.motor, params.aircraft
    frac = np.linspace(0.0, 1.0, N_SPEEDS)
    limit = np.minimum(grid.speed_limit[:-1], grid.speed_limit[1:])
    v = 0.05 + (limit[:, None] - 0.05) * frac[None, :]
    b = v**2
    kappa = interval_curvature(grid.s, grid.curvature)[0]
    viol, eff = steady_violations(kappa, effort, params, b)
    worst_over_limits = viol.max(axis=0)
    best = worst_over_limits.argmin(axis=1)
    rows = np.arange(kappa.size)
    margin = worst_over_limits[rows, best]
    if margin.max() <= 1e-9:
        return None
    i = int(margin.argmax())
    j = int(best[i])
    which = int(viol[:, i, j].argmax())
    place = _place(grid, i)
    at_limit = j == N_SPEEDS - 1
    speed = (f"at the {v[i, j]:.1f} m/s limit" if at_limit
             else f"at its best speed {v[i, j]:.1f} m/s")
    if which == 2:
        need = abs(eff[i, j, 2])
        return (f"{place} needs nose-gear force {need / 1e3:.1f} kN > "
                f"{ac.nose_force_max / 1e3:.1f} kN {speed}")
    torque = max(abs(eff[i, j, 0]), abs(eff[i, j, 1]))
    if which == 0:
        return (f"{place} needs motor torque {torque / 1e3:.1f} kN m > "
                f"{mo.torque_max / 1e3:.1f} kN m {speed}")
    line = power_cap(b, kappa, params)[i, j]
    return (f"{place} needs motor torque {torque / 1e3:.1f} kN m > power limit "
            f"{line / 1e3:.1f} kN m {speed}")


def diagnose_infeasible(grid: Grid, effort: EffortMap, params: Params, status: str) -> str:
    """The reason a solve failed, as one line."""
    pl = params.planner
    if pl.heat_limit is not None:  # first: a binding budget can look like a local limit
        free = _without_heat_limit(grid, effort, params)
        if free is not None:
            return _heat_budget(grid, pl.heat_limit, free)
    steady = steady_infeasibility(grid, effort, params)
    if steady:
        return f"infeasible: {steady}"
    return (f"infeasible (solver status {status}): every point can be held at a steady speed, "
            f"but no speed profile links them within the torque and power limits from "
            f"{pl.start_speed} m/s to {pl.end_speed} m/s")


def diagnose_solver_error(grid: Grid, effort: EffortMap, params: Params) -> str | None:
    """After a numerical failure (status solver_error): the diagnosis if the problem is
    infeasible, None if it is not (then the failure is numerical, not the route's).

    The feasible set does not depend on the objective weight epsilon, so the same constraints
    are solved again with another weight (the time objective, or a mix if epsilon was 1 already);
    a free-sideslip map elastic and within |beta| <= BETA_MAX, as in _without_heat_limit (effort
    bounds soft, the heat budget hard). An infeasible answer there is diagnosed as infeasible.
    """
    pl = params.planner
    check = _relaxed_solve(grid, effort, params, 1.0 if pl.epsilon < 1.0 else 0.5,
                           pl.heat_limit)
    if check.status in ("infeasible", "infeasible_inaccurate"):
        return diagnose_infeasible(grid, effort, params, check.status)
    return None


def _relaxed_solve(grid: Grid, effort: EffortMap, params: Params, epsilon: float,
                   heat_limit: float | None) -> Solution:
    """One solve at the given weight and heat budget; a free-sideslip map elastic and with
    beta only within |beta| <= BETA_MAX (a relaxation of the sequential solve)."""
    if effort.D_beta is None:
        return solve(Request(grid=grid, effort=effort, params=params, epsilon=epsilon,
                             heat_limit=heat_limit))
    return solve(Request(grid=grid, effort=effort, params=params, epsilon=epsilon,
                         heat_limit=heat_limit, elastic=1.0, beta_hat=np.zeros(grid.n_points),
                         beta_trust=BETA_MAX))


def _without_heat_limit(grid: Grid, effort: EffortMap, params: Params,
                        sol: Solution | None = None) -> Solution | None:
    """The heat-free solution if dropping the heat budget makes the problem solvable, else None.

    A free-sideslip map is solved elastic, as the sequential solve does (effort bounds soft:
    any weight gives the same feasibility), around the last sideslip if `sol` is given (which
    then must need no slack), else with beta only within |beta| <= BETA_MAX (a relaxation).
    """
    pl = params.planner
    if effort.D_beta is None or sol is None:
        free = _relaxed_solve(grid, effort, params, pl.epsilon, None)
        return free if free.status == "optimal" else None
    tangent = np.maximum(sol.b, 1e-6) if pl.power_model == "exact" else None
    free = solve(Request(grid=grid, effort=effort, params=params, epsilon=pl.epsilon,
                         heat_limit=None, tangent_at=tangent, elastic=1.0, beta_hat=sol.beta))
    if free.status == "optimal" and free.slack is not None and free.slack.max() <= NO_SLACK:
        return free
    return None


def _heat_budget(grid: Grid, heat_limit: float, free: Solution) -> str:
    return (f"infeasible: the route cannot be driven within planner.heat_limit = "
            f"{heat_limit:.4g} N^2 m^2 s per motor (without the limit the solve uses "
            f"{_plan_heat(grid, free):.4g})")


def _plan_heat(grid: Grid, sol: Solution) -> float:
    dt = interval_times(grid.s, np.sqrt(np.maximum(sol.b, 0)))
    return max(heat_integral(sol.torque_l, dt), heat_integral(sol.torque_r, dt))


def diagnose_slack(grid: Grid, effort: EffortMap, params: Params, sol: Solution) -> str:
    """Where an elastic (sideslip) plan still needed to exceed a bound, and which; or the
    heat budget, where the same linearisation solves within every bound without it."""
    mo, ac, pl = params.motor, params.aircraft, params.planner
    if pl.heat_limit is not None:
        free = _without_heat_limit(grid, effort, params, sol)
        if free is not None:
            return _heat_budget(grid, pl.heat_limit, free)
    if sol.slack is None:
        raise ValueError("diagnose_slack: the solve was not elastic (no slack)")
    i = int(np.argmax(sol.slack))
    place = _place(grid, i)
    v = np.sqrt(max(0.5 * (sol.b[i] + sol.b[i + 1]), 0.0))
    torque = max(abs(sol.torque_l[i]), abs(sol.torque_r[i]))
    if abs(sol.nose_force[i]) / ac.nose_force_max >= torque / mo.torque_max:
        need = (f"nose-gear force {abs(sol.nose_force[i]) / 1e3:.1f} kN > "
                f"{ac.nose_force_max / 1e3:.1f} kN")
    else:
        need = (f"motor torque {torque / 1e3:.1f} kN m > its limit at {v:.1f} m/s")
    return (f"infeasible: {place} needs {need} at {v:.1f} m/s with the sideslip model "
            f"(no self-consistent sideslip within the limits)")


def _place_at(s: float, kappa: float) -> str:
    return (f"turn at s = {s:,.0f} m (R = {1 / abs(kappa):,.0f} m)" if kappa != 0
            else f"straight at s = {s:,.0f} m")


def _place(grid: Grid, i: int) -> str:
    """Interval i, named by its midpoint."""
    return _place_at(0.5 * (grid.s[i] + grid.s[i + 1]),
                     0.5 * (grid.curvature[i] + grid.curvature[i + 1]))


def _node_place(grid: Grid, i: int) -> str:
    return _place_at(grid.s[i], grid.curvature[i])


def diagnose_limits(grid: Grid, params: Params, sol: Solution, slip: Sideslip) -> str:
    """Where the closest plan (the elastic optimum) still breaks a flyability limit: the
    motor temperature (13), the steering angle or rate, or the jerk; and by how much."""
    ac, mo, pl = params.aircraft, params.motor, params.planner
    name, arr = max((sol.limit_slack or {}).items(),
                    key=lambda kv: float(kv[1].max(initial=0.0)))
    v = np.sqrt(np.maximum(sol.b, 0.0))
    dt = interval_times(grid.s, v)
    if name == "temperature":
        temps = {side: temperature(tq, dt, mo)
                 for side, tq in (("left", sol.torque_l), ("right", sol.torque_r))}
        side = max(temps, key=lambda k: temps[k].max())
        over = np.flatnonzero(temps[side] > mo.temperature_max)
        i = int(over[0]) if over.size else int(np.argmax(temps[side]))
        return (f"infeasible: the motors cannot stay within motor.temperature_max = "
                f"{mo.temperature_max:g} degC (eq. 13): the closest plan passes it at the "
                f"{_node_place(grid, i)} and reaches {temps[side].max():.1f} degC ({side} motor) "
                f"at s = {grid.s[int(np.argmax(temps[side]))]:,.0f} m")
    i = int(np.argmax(arr))  # an interval (angle) or the interior node i + 1 (rates)
    if name.startswith("reversal"):
        what = "nose-gear force" if name.endswith("nose_force") else "differential torque"
        return (f"infeasible: the {what} cannot be planned without a reversal (a step back of "
                f"more than 10 % of its bound right after a step forward); the closest plan "
                f"still needs one, {arr.max():.2f} of the bound beyond")
    delta = steering_angle(sol.nose_force, interval_curvature(grid.s, grid.curvature)[0],
                           slip, ac)
    if name == "steering_angle":
        return (f"infeasible: {_place(grid, i)} needs nose-wheel steering "
                f"{np.rad2deg(abs(delta[i])):.0f} deg > aircraft.steering_angle_max = "
                f"{_degrees(ac.steering_angle_max):.0f} deg")
    if name == "steering_rate":
        rate = abs(step_rates(delta, dt)[i])
        return (f"infeasible: {_node_place(grid, i + 1)} needs steering rate "
                f"{np.rad2deg(rate):.0f} deg/s > aircraft.steering_rate_max = "
                f"{_degrees(ac.steering_rate_max):.0f} deg/s at {v[i + 1]:.1f} m/s")
    if name == "start_jerk":
        return (f"infeasible: the start state's acceleration cannot be followed within "
                f"planner.jerk_max = {pl.jerk_max:g} m/s^3: the closest plan starts at "
                f"{sol.a[0]:.3f} m/s^2")
    jerk = abs(step_rates(sol.a, dt)[i])
    return (f"infeasible: {_node_place(grid, i + 1)} needs jerk {jerk:.2f} m/s^3 > "
            f"planner.jerk_max = {pl.jerk_max:g} m/s^3")


def _degrees(angle: float | None) -> float:
    """An angle bound in degrees (nan for none)."""
    return float(np.rad2deg(angle)) if angle is not None else float("nan")


def diagnose_deadline(grid: Grid, earliest: np.ndarray) -> str:
    """The first deadline that cannot be met, with the earliest possible arrival there
    (s after the start, per node: the time-optimal plan's arrival times)."""
    due = grid.deadline
    if due is None:
        raise ValueError("diagnose_deadline: the grid has no deadlines")
    nodes = grid.deadline_nodes
    late = earliest[nodes] - due[nodes]
    k = int(nodes[np.argmax(late)])
    return (f"infeasible: arrive_by {due[k]:.1f} s at s = {grid.s[k]:,.1f} m cannot "
            f"be met: the earliest possible arrival there is {earliest[k]:.1f} s "
            f"(time-optimal plan)")
