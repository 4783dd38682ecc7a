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

import cvxpy as cp
import numpy as np

from ..route.operators import (
    interval_derivative_matrix,
    interval_second_derivative_matrix,
    midpoints,
)
from ..route.schedule import rest_nodes
from .clarabel_backend import options
from .problem import (
    BETA_MAX,
    DEADLINE_WEIGHT,
    LIMIT_WEIGHT,
    REVERSAL_ROW_SHARE,
    SMOOTHING,
    LimitRows,
    Request,
    Solution,
    deadline_rows,
    failed,
    idle_time_to_slot,
    power_caps,
)


def _rotated_soc(x: cp.Expression, y: cp.Expression, *z: cp.Expression) -> cp.Constraint:
    """Elementwise sum(z_k^2) <= x * y with x, y >= 0, as ||(2 z, x - y)|| <= x + y."""
    return cp.SOC(x + y, cp.vstack([2 * zk for zk in z] + [x - y]), axis=0)


def solve(request: Request) -> Solution:
    """Solve eq. (33) of the request (problem.Request: its fields and units) on its grid
    with objective eps*C_T + (1-eps)*C_F.

    beta' = interval_derivative_matrix(s) beta on the intervals with a free sideslip.
    limits: the temperature (13), steering (4) and jerk limits, see LimitRows.
    """
    grid, effort, params = request.grid, request.effort, request.params
    epsilon, heat_limit, tangent_at = request.epsilon, request.heat_limit, request.tangent_at
    elastic, beta_hat, beta_trust = request.elastic, request.beta_hat, request.beta_trust
    limits = request.limits
    t0 = time.perf_counter()
    ac, mo, apu, pl = params.aircraft, params.motor, params.apu, params.planner
    n, ds = grid.n_points, grid.ds
    coefficients = [effort.A, effort.B, effort.C, effort.D_beta, effort.D_dbeta, effort.D_ddbeta]
    if not all(np.all(np.isfinite(c)) for c in coefficients if c is not None):
        return failed(status="invalid_data", n=n, solve_time=0.0,
                      setup_time=time.perf_counter() - t0)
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

    def affine(col: int, b_at: cp.Expression = b_mid) -> cp.Expression:
        out = (cp.multiply(effort.A[:, col], a) + cp.multiply(effort.B[:, col], b_at)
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
        # eq. (11) torque bounds (elastic: plus slack)
        cp.abs(tl) <= 1 + sigma, cp.abs(tr) <= 1 + sigma,
        # eq. (30) epigraphs: c^2 <= b (where it moves), d (c_i + c_i+1) >= 1
        _rotated_soc(bt[moving], np.ones(moving.size), c[moving]) if rest.size
        else _rotated_soc(bt, np.ones(n), c),
        _rotated_soc(d, c[:-1] + c[1:], np.ones(m)),
    ]
    # the nose-gear bound: on the held force with the free sideslip, else at both ends' b of
    # each interval (conic.build says why)
    cons += ([cp.abs(f) <= 1 + sigma] if free else
             [cp.abs(affine(2, end) / f_ref) <= 1 + sigma for end in (b[:-1], b[1:])])
    if rest.size:  # hold-short stops: v = 0 there; c = 0 where at rest
        cons += [bt[grid.stops] == 0, c[rest] == 0]
    if free:
        cons += [cp.abs(beta) <= BETA_MAX, cp.abs(beta - beta_hat) <= beta_trust]
    # the power limit holds at both ends' speeds of each interval: for a torque held over the
    # interval that is the whole interval (the speed is monotone in it). Per wheel a cap
    # c0 - k b: eq. (28), the power line, applied to driving and braking as in (33); or eq.
    # (12) with the wheel speeds (1 -/+ a kappa) v / R_R, as tangents at tangent_at
    for tt, (c0, k) in zip((tl, tr), power_caps(grid, params, tangent_at)):
        cap = (c0 - cp.multiply(k, b)) / t_ref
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
        decay, gain = limits.thermal.decay, limits.thermal.gain
        span = mo.temperature_max - mo.ambient_temperature
        rise = slack("temperature", n)
        for g in heat:
            theta = cp.Variable(n)
            cons += [theta[0] == (mo.start_temperature - mo.ambient_temperature) / span,
                     theta[1:] >= cp.multiply(decay, theta[:-1])
                     + cp.multiply(mo.heat_coefficient * heat_scale / span * gain * ds, g),
                     theta <= 1 + rise]
    if limits.dt_tangent is not None and m > 1:
        tangent = limits.dt_tangent
        dt0, g_lo, g_hi, b_hat = tangent.dt, tangent.slope_start, tangent.slope_end, tangent.b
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
        st = limits.steering
        delta0, d_force, d_beta, d_dbeta = st.angle, st.d_force, st.d_beta, st.d_dbeta
        force0, beta0, dbeta0 = st.force, st.beta, st.dbeta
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
            problem.solve(solver=cp.CLARABEL, verbose=False, **options(params.solver))
    except cp.error.SolverError:
        return failed(status="solver_error", n=n, solve_time=0.0,
                      setup_time=time.perf_counter() - t0)
    stats = problem.solver_stats
    setup = time.perf_counter() - t0 - float(stats.solve_time or 0.0)
    status = problem.status
    if status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return failed(status=status, n=n, solve_time=float(stats.solve_time or 0.0),
                      setup_time=setup)
    heat = (tuple(float(h.value) for h in heat_vars) if heat_vars else (np.nan, np.nan))
    return Solution(
        status=status, objective=float(objective.value), b=b.value, a=a.value,
        torque_l=t_ref * tl.value, torque_r=t_ref * tr.value, nose_force=f_ref * f.value,
        travel_time=float(travel_time.value), drive_fuel=float(drive_fuel.value), heat=heat,
        solve_time=float(stats.solve_time or 0.0), setup_time=setup,
        slack=None if elastic is None else np.maximum(sigma.value, 0.0),
        beta=beta.value if free else None,
        limit_slack={k: np.maximum(v.value, 0.0) for k, v in slack_vars.items()})
