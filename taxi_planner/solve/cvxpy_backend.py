"""The convex optimal path-following problem, eq. (33), solved with cvxpy and Clarabel.

Discretisation (model notes 5), staggered: b = v^2 (and a free sideslip beta) at the grid
nodes; the efforts (T_l, T_r, F_yf) are held over each interval, with the interval's exact
acceleration a = (b[i+1] - b[i]) / (2 ds[i]) (eq. 18 for constant a), b at the midpoint the
mean of the ends, and beta, beta' and beta'' at the midpoint from the nodes. The travel time
T = sum 2 ds / (sqrt b[i] + sqrt b[i+1]) is exact for that constant acceleration. A one-step
scheme has no parasitic mode: every node pattern of b and beta is seen by the efforts
(trapezoidal collocation with a at the nodes left an odd-even mode in a, and central
differences one in beta', on which the corner efforts zig-zagged; README, issue 7).
Every variable is scaled to order 1 (model notes 6): b by v_ref^2, torques by T_max,
the nose force by F_yf,max, sqrt(b) by v_ref.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ..model.flyability import REVERSAL_SHARE
from ..model.vehicle import EffortMap, wheel_speed_factors
from ..params import Params
from ..route.geometry import Grid
from ..route.operators import (
    interval_derivative_matrix,
    interval_second_derivative_matrix,
    midpoints,
)
from ..route.schedule import rest_nodes

VERBOSE = False
# Clarabel's 1e-8 defaults sit at the edge of double precision for this problem: the
# residuals reach 1e-11, then the duality gap stalls between 1e-8 and 1e-6 on round-off.
# A 1e-6 relative gap is the target. Where the gap stalls just above it (1.6e-6 on the
# reference route's later solves), Clarabel reports AlmostSolved ("optimal_inaccurate") at
# its reduced tolerances (a 5e-5 gap, 1e-4 feasibility), inside the sequential loop's SEQ_TOL;
# every answer is verified independently anyway (plan.verify: bounds to 1e-5 relative).
# Tighter reduced tolerances turn such stalls into failed solves (MEL_r16 then has no plan).
SMOOTHING = 1e-5  # weight of the total variation of a (s^2/m) in the scaled objective
BETA_MAX = 0.8  # rad, physical bound on a free sideslip
BETA_TRUST = 0.2  # rad, trust region of a free sideslip around its linearisation point
SOLVER_OPTS = dict(tol_gap_abs=1e-6, tol_gap_rel=1e-6, tol_feas=1e-7)
REVERSAL_ROW_SHARE = REVERSAL_SHARE * (1 - 1e-3)  # of the bound, a little inside the count's
LIMIT_WEIGHT = 100.0  # exact L1 penalty per unit of slack on the issue-7 limits (scaled)
DEADLINE_WEIGHT = 1e3  # the same per unit of deadline slack (of the deadline)


@dataclass(frozen=True)
class LimitRows:
    """The flyability limits, linearised at the previous iterate (plan.solve_sequential).

    thermal: (decay, gain) per interval of eq. (13) at the previous interval times
      (model.cooling_factors), or None for no temperature limit.
    dt_tangent: (dt0, g_lo, g_hi, b_hat), the tangent of the interval times at b_hat
      (model.interval_time_tangent); needed by the rate limits.
    steering: (delta0, d_force, d_beta, d_dbeta, force0, beta0, dbeta0), eq. (4) linearised
      (model.steering_slopes), or None without steering limits.
    reversal: ((steps, directions) of F_yf, (steps, directions) of T_r - T_l), the rows
      d (x_k+1 - x_k) >= -10 % of the bound against reversals (model.flyability.reversal_rows,
      collected by the sequential loop), or None.
    start_acceleration: the start state's acceleration a0 (m/s^2), or None: with a jerk
      limit, |a_0 - a0| <= jerk_max dt_0 / 2 on the first interval (dt_0 by dt_tangent).
    Every limit is elastic with its own slack at LIMIT_WEIGHT: each solve is feasible, and a
    plan is accepted only with zero slack; the slack says where a limit cannot be met.
    """

    thermal: tuple | None = None
    dt_tangent: tuple | None = None
    steering: tuple | None = None
    reversal: tuple | None = None
    start_acceleration: float | None = None


@dataclass(frozen=True)
class Solution:
    """Raw optimiser output in SI units: b and beta per grid node, a and the efforts per
    interval (held from node i to node i+1), the slacks per interval or node as their rows."""

    status: str
    objective: float  # eps * time + (1 - eps) * fuel, in s and kg as eq. (33) mixes them
    b: np.ndarray  # m^2/s^2
    a: np.ndarray  # m/s^2, per interval
    torque_l: np.ndarray  # N m
    torque_r: np.ndarray  # N m
    nose_force: np.ndarray  # N
    travel_time: float  # s, from the solver's epigraph variables
    drive_fuel: float  # kg, from the solver's epigraph variables
    heat: tuple[float, float]  # N^2 m^2 s, solver's (left, right); nan if not modelled
    solve_time: float  # s, Clarabel's own time
    setup_time: float  # s, building and compiling the problem
    slack: np.ndarray | None = None  # elastic mode: bound violation per point (of T_max, F_max)
    beta: np.ndarray | None = None  # rad, the free sideslip where the effort map has one
    limit_slack: dict | None = None  # name -> slack per point / interval of LimitRows' limits


def _rotated_soc(x: cp.Expression, y: cp.Expression, *z: cp.Expression) -> cp.Constraint:
    """Elementwise sum(z_k^2) <= x * y with x, y >= 0, as ||(2 z, x - y)|| <= x + y."""
    return cp.SOC(x + y, cp.vstack([2 * zk for zk in z] + [x - y]), axis=0)


def power_tangent(b_hat: np.ndarray, wheel_factor: np.ndarray, params: Params,
                  stops: np.ndarray | None = None):
    """Tangent of the exact power limit (12) at b_hat: T <= T0 - k (b - b_hat), per node.

    |T| omega <= P_max with omega = wheel_factor * sqrt(b) / R_R gives
    |T| <= f(b) = P_max R_R / (wheel_factor sqrt b). f is convex, so its tangent lies below it:
    a conservative, convex restriction that is exact at b_hat (model notes 7).
    stops: nodes where b = 0 (hold-short stops): no power there, the cap is T_max (k = 0)
    instead of the tangent's unbounded slope.
    """
    pr = params.motor.power_max * params.aircraft.wheel_radius / np.maximum(wheel_factor, 0.05)
    b_hat = np.maximum(b_hat, 1e-6)
    top, k = pr / np.sqrt(b_hat), 0.5 * pr * b_hat**-1.5
    if stops is not None and stops.size:
        top[stops], k[stops] = params.motor.torque_max, 0.0
    return top, k


def deadline_rows(grid: Grid, v_ref: float) -> tuple[sp.csr_matrix, np.ndarray]:
    """The deadlines as rows L d <= r on the inverse interval speeds d (eq. 30's epigraph):
    per deadline node k, (time to k + the dwell of the stops before k) / T_k <= 1, with the
    time to k = 2 / v_ref * sum of ds_i d_i over the intervals before k."""
    nodes = grid.deadline_nodes
    due = grid.deadline[nodes]
    before = np.arange(grid.n_points - 1)[None, :] < nodes[:, None]
    rows = sp.csr_matrix(before * (2 * grid.ds / v_ref)[None, :] / due[:, None])
    return rows, 1.0 - grid.waited()[nodes] / due


def idle_time_to_slot(grid: Grid, travel_time, late_last):
    """The APU's running time in s that eq. (32) charges idle fuel for. With a deadline at
    the end (a take-off slot) the APU runs until the slot whether the aircraft waits at the
    holding point or not: max(T, T_end), which is T_end (1 + late) at the optimum, late being
    the end row's deadline slack (minimised, and >= T / T_end - 1 by deadline_rows). Without
    one, the travel time T. Either expression may be affine in cvxpy's or conic's terms."""
    if grid.deadline_nodes[-1] != grid.n_points - 1:
        return travel_time
    return (late_last + 1.0) * float(grid.deadline[-1])


def solve(grid: Grid, effort: EffortMap, params: Params, epsilon: float,
          heat_limit: float | None, tangent_at: np.ndarray | None = None,
          elastic: float | None = None, beta_hat: np.ndarray | None = None,
          beta_trust: float = BETA_TRUST, limits: LimitRows | None = None) -> Solution:
    """Solve eq. (33) on the grid with objective eps*C_T + (1-eps)*C_F.

    effort: the effort map at the interval midpoints (model.effort_map of the interval
    curvature), one row per interval.

    tangent_at: None applies the paper's power line (28); an array of b (m^2/s^2) per node
    applies the tangent of the exact power limit (12) there instead, for each wheel.
    elastic: if given, every effort bound may be exceeded by a slack sigma >= 0 per interval
    (in units of T_max and F_yf,max) at a cost of `elastic` per unit in the scaled objective
    (an exact L1 penalty: zero slack whenever the hard problem is feasible and the weight is
    large enough). The solution's `slack` reports it.
    beta_hat: with an effort map that has a free sideslip, the sideslip it was linearised at;
    beta is then a variable within beta_trust of it (and |beta| <= BETA_MAX), with
    beta' = interval_derivative_matrix(s) beta on the intervals.
    limits: the temperature (13), steering (4) and jerk limits, see LimitRows.
    """
    t0 = time.perf_counter()
    ac, mo, apu, pl = params.aircraft, params.motor, params.apu, params.planner
    n, ds = grid.n_points, grid.ds
    coefficients = [effort.A, effort.B, effort.C, effort.D_beta, effort.D_dbeta, effort.D_ddbeta]
    if not all(np.all(np.isfinite(c)) for c in coefficients if c is not None):
        nan = np.full(n, np.nan)
        return Solution("invalid_data", np.nan, nan, nan, nan, nan, nan, np.nan, np.nan,
                        (np.nan, np.nan), 0.0, time.perf_counter() - t0)
    v_ref = float(np.max(grid.speed_limit))
    b_ref, t_ref, f_ref = v_ref**2, mo.torque_max, ac.nose_force_max
    m = n - 1  # intervals: the efforts are held over each

    bt = cp.Variable(n, name="b")  # b / v_ref^2 at the nodes
    tl, tr = cp.Variable(m, name="T_l"), cp.Variable(m, name="T_r")  # T / T_max
    f = cp.Variable(m, name="F_yf")  # F_yf / F_yf,max
    c = cp.Variable(n, name="sqrt_b")  # c <= sqrt(b) / v_ref
    d = cp.Variable(m, name="inv_speed")  # d >= v_ref / (sqrt b_i + sqrt b_i+1)
    b = b_ref * bt
    rest = rest_nodes(grid, params.planner)
    moving = np.setdiff1d(np.arange(n), rest)  # the nodes where the aircraft moves
    # eq. (18) per interval, exactly: constant a over the interval, b_mid the ends' mean
    a = cp.multiply(b_ref / (2 * ds), bt[1:] - bt[:-1])
    b_mid = midpoints(b)
    sigma = cp.Variable(m, nonneg=True, name="slack") if elastic is not None else 0.0

    free = effort.D_beta is not None
    if free:
        beta = cp.Variable(n, name="beta")  # at the nodes
        beta_mid = midpoints(beta)
        dbeta = interval_derivative_matrix(grid.s) @ beta
        ddbeta = interval_second_derivative_matrix(grid.s) @ beta

    def affine(col: int) -> cp.Expression:
        out = (cp.multiply(effort.A[:, col], a) + cp.multiply(effort.B[:, col], b_mid)
               + effort.C[:, col])
        if free:
            out = (out + cp.multiply(effort.D_beta[:, col], beta_mid)
                   + cp.multiply(effort.D_dbeta[:, col], dbeta)
                   + cp.multiply(effort.D_ddbeta[:, col], ddbeta))
        return out

    cons = [
        # eqs. (23)-(25) through the effort map at the interval midpoints, each row scaled by
        # its effort's bound
        tl == affine(0) / t_ref,
        tr == affine(1) / t_ref,
        f == affine(2) / f_ref,
        # eq. (34) speed limits and the boundary speeds
        bt <= grid.speed_limit**2 / b_ref,
        bt[0] == pl.start_speed**2 / b_ref,
        bt[-1] == pl.end_speed**2 / b_ref,
        # eq. (11) torque bounds and the nose-gear bound (elastic: plus slack)
        cp.abs(tl) <= 1 + sigma, cp.abs(tr) <= 1 + sigma, cp.abs(f) <= 1 + sigma,
        # eq. (30) epigraphs: c^2 <= b (where it moves), d (c_i + c_i+1) >= 1
        _rotated_soc(bt[moving], np.ones(moving.size), c[moving]) if rest.size
        else _rotated_soc(bt, np.ones(n), c),
        _rotated_soc(d, c[:-1] + c[1:], np.ones(m)),
    ]
    if rest.size:  # hold-short stops: v = 0 there; c = 0 where at rest
        cons += [bt[grid.stops] == 0, c[rest] == 0]
    if free:
        cons += [cp.abs(beta) <= BETA_MAX, cp.abs(beta - beta_hat) <= beta_trust]
    # the power limit holds at both ends' speeds of each interval: for a torque held over the
    # interval that is the whole interval (the speed is monotone in it)
    if tangent_at is None:
        # eq. (28) power line, applied to driving and braking as in (33)
        power_line = 1 - mo.power_slope * (b - mo.power_knee) / t_ref
        for end in (power_line[:-1], power_line[1:]):
            cons += [cp.abs(tl) <= end + sigma, cp.abs(tr) <= end + sigma]
    else:
        # eq. (12) with the wheel speeds (1 -/+ a kappa) v / R_R, as tangents at tangent_at
        for tt, factor in zip((tl, tr), wheel_speed_factors(grid.curvature, ac)):
            top, k = power_tangent(tangent_at, factor, params, rest)
            cap = (top - cp.multiply(k, b - tangent_at)) / t_ref
            cons += [cp.abs(tt) <= cap[:-1] + sigma, cp.abs(tt) <= cap[1:] + sigma]

    travel_time = 2 * (ds @ d) / v_ref  # eq. (30)
    if grid.dwell is not None:  # the stops' dwells, a constant
        travel_time = travel_time + float(grid.dwell.sum())
    fuel_terms = epsilon < 1
    drive_fuel = cp.Constant(0.0)
    if fuel_terms:
        pos_l, pos_r = cp.Variable(m, nonneg=True), cp.Variable(m, nonneg=True)
        cons += [pos_l >= tl, pos_r >= tr]
        # eq. (32): c_1 / R_R * integral of (T_l^+ + T_r^+) ds, exact for held torques
        drive_fuel = apu.fuel_per_watt * t_ref / ac.wheel_radius * (ds @ (pos_l + pos_r))
    limits = limits or LimitRows()
    heat_vars, heat_scale = None, t_ref**2 / v_ref
    if heat_limit is not None or limits.thermal is not None:
        # the heat of each interval, dt T^2 = 2 ds T^2 / (sqrt b_i + sqrt b_i+1), is
        # heat_scale * ds * g with g * (c_i + c_i+1) >= 2 T^2
        heat = []
        for tt in (tl, tr):
            g = cp.Variable(m)
            cons.append(_rotated_soc(g, c[:-1] + c[1:], np.sqrt(2) * tt))
            heat.append(g)
    if heat_limit is not None:
        # eq. (29): the sum of the interval heats, row scaled to order 1
        heat_vars = [heat_scale * (ds @ g) for g in heat]
        cons += [(heat_scale / heat_limit) * (ds @ g) <= 1 for g in heat]
    slack_vars: dict[str, cp.Variable] = {}

    def slack(name: str, size: int) -> cp.Variable:
        slack_vars[name] = cp.Variable(size, nonneg=True, name=f"slack_{name}")
        return slack_vars[name]

    if limits.thermal is not None:
        # eq. (13) per interval, theta in units of (theta_max - theta_amb) above ambient:
        # theta_k+1 >= decay theta_k + k_h gain heat_k. Exact where it is tight, and theta is
        # only bounded from above, so any feasible theta bounds the true temperature.
        decay, gain = limits.thermal
        span = mo.temperature_max - mo.ambient_temperature
        rise = slack("temperature", n)
        for g in heat:
            theta = cp.Variable(n)
            cons += [theta[0] == (mo.start_temperature - mo.ambient_temperature) / span,
                     theta[1:] >= cp.multiply(decay, theta[:-1])
                     + cp.multiply(mo.heat_coefficient * heat_scale / span * gain * ds, g),
                     theta <= 1 + rise]
    if limits.dt_tangent is not None and m > 1:
        dt0, g_lo, g_hi, b_hat = limits.dt_tangent
        # the time between neighbouring intervals' midpoints, (dt_k + dt_k+1) / 2, by the
        # tangent of the interval times (a lower bound, so every rate bound below is
        # conservative), as a fraction of its value at b_hat
        dt_tan = dt0 + (cp.multiply(g_lo, b[:-1] - b_hat[:-1])
                        + cp.multiply(g_hi, b[1:] - b_hat[1:]))
        gap0 = midpoints(dt0)
        gap_rel = cp.multiply(0.5 / gap0, dt_tan[:-1] + dt_tan[1:])
        if pl.jerk_max is not None:  # |a_k+1 - a_k| <= j_max * gap
            cons.append(cp.abs(cp.diff(a)) / (pl.jerk_max * gap0) <= gap_rel + slack("jerk", m - 1))
        if pl.jerk_max is not None and limits.start_acceleration is not None:
            # continuity with the start state: |a_0 - a0| <= j_max dt_0 / 2
            cons.append(cp.abs(a[:1] - limits.start_acceleration) / (pl.jerk_max * dt0[0] / 2)
                        <= dt_tan[:1] / dt0[0] + slack("start_jerk", 1))
    if limits.steering is not None:
        delta0, d_force, d_beta, d_dbeta, force0, beta0, dbeta0 = limits.steering
        delta = delta0 + cp.multiply(d_force, f_ref * f - force0)  # eq. (4) linearised
        if free:
            delta = (delta + cp.multiply(d_beta, beta_mid - beta0)
                     + cp.multiply(d_dbeta, dbeta - dbeta0))
        if ac.steering_angle_max is not None:
            cons.append(cp.abs(delta) / ac.steering_angle_max <= 1 + slack("steering_angle", m))
        if ac.steering_rate_max is not None and limits.dt_tangent is not None and m > 1:
            cons.append(cp.abs(cp.diff(delta)) / (ac.steering_rate_max * gap0)
                        <= gap_rel + slack("steering_rate", m - 1))
    if limits.reversal is not None:
        # d (x_k+1 - x_k) >= -10 % of the bound on the steps of earlier reversals
        # (model.flyability.reversal_rows); scaled, the bound is 1
        for name, x, (steps, dirs) in zip(("reversal_nose_force", "reversal_torque"),
                                          (f, tr - tl), limits.reversal):
            if steps.size:
                cons.append(cp.multiply(dirs, x[steps + 1] - x[steps])
                            >= -REVERSAL_ROW_SHARE - slack(name, steps.size))
    if grid.deadline is not None:  # required arrival times, elastic (DEADLINE_WEIGHT)
        rows, bound = deadline_rows(grid, v_ref)
        late = cp.Variable(bound.size, nonneg=True, name="slack_deadline")
        cons.append(rows @ d <= bound + late)
        idle_time = idle_time_to_slot(grid, travel_time, late[-1])
    else:
        idle_time = travel_time
    fuel = apu.idle_fuel_flow * idle_time + drive_fuel  # eq. (32), idling to the slot
    objective = epsilon * travel_time + (1 - epsilon) * fuel  # eq. (33)
    # objective scale: the cost of a plan at v_ref
    t_nominal = float((grid.s[-1] - grid.s[0]) / v_ref)
    cost_scale = (epsilon + (1 - epsilon) * apu.idle_fuel_flow) * t_nominal
    penalty = elastic * cp.sum(sigma) if elastic is not None else 0.0
    penalty = penalty + LIMIT_WEIGHT * sum(cp.sum(v) for v in slack_vars.values())
    if grid.deadline is not None:
        penalty = penalty + DEADLINE_WEIGHT * cp.sum(late)
        slack_vars["deadline"] = late
    # The efforts see b through the interval means and the accelerations; an alternating b
    # under a binding midpoint bound (the nose-gear force in a tight arc) is seen by the time
    # only at second order, so the solver's tolerance leaves it in a (chatter of the torque
    # sum); a tiny total-variation term on a picks the smooth optimum.
    smoothing = SMOOTHING * cp.norm1(cp.diff(a)) if m > 1 else 0.0
    problem = cp.Problem(cp.Minimize(objective / cost_scale + smoothing + penalty), cons)
    try:
        with warnings.catch_warnings():  # the status is handled below; no stray warnings
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL, verbose=VERBOSE, **SOLVER_OPTS)
    except cp.error.SolverError:
        nan = np.full(n, np.nan)
        return Solution("solver_error", np.nan, nan, nan, nan, nan, nan, np.nan, np.nan,
                        (np.nan, np.nan), 0.0, time.perf_counter() - t0)
    stats = problem.solver_stats
    setup = time.perf_counter() - t0 - float(stats.solve_time or 0.0)
    status = problem.status
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        nan = np.full(n, np.nan)
        return Solution(status, np.nan, nan, nan, nan, nan, nan, np.nan, np.nan, (np.nan, np.nan),
                        float(stats.solve_time or 0.0), setup)
    heat = (tuple(float(h.value) for h in heat_vars) if heat_vars else (np.nan, np.nan))
    return Solution(
        status=status, objective=float(objective.value), b=b.value, a=a.value,
        torque_l=t_ref * tl.value, torque_r=t_ref * tr.value, nose_force=f_ref * f.value,
        travel_time=float(travel_time.value), drive_fuel=float(drive_fuel.value), heat=heat,
        solve_time=float(stats.solve_time or 0.0), setup_time=setup,
        slack=None if elastic is None else np.maximum(sigma.value, 0.0),
        beta=beta.value if free else None,
        limit_slack={k: np.maximum(v.value, 0.0) for k, v in slack_vars.items()})
