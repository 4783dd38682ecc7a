"""The readable reference model of eq. (33), written in cvxpy from the paper: an oracle for
the planner's conic build (solve.conic over solve.constraints) and its Clarabel back end.

It takes the planner's problem.Request (the grid, the effort map of eqs. (23)-(25) at the
interval midpoints, the params and the linearised limit rows) and returns its Solution, and
shares with the planner only that input, the problem's constants (the weights of the scaled
objective, BETA_MAX, the reversal share) and Clarabel's settings (params.Solver): every row
is written here again, with cvxpy's equalities where the conic build substitutes, every row
kept where the conic build leaves out the redundant ones, and its own power caps and
deadline rows.

Discretisation (model notes 5), staggered: b = v^2 (and a free sideslip beta) at the grid
nodes; the efforts (T_l, T_r, F_yf) are held over each interval, with the interval's exact
acceleration a = (b[i+1] - b[i]) / (2 ds[i]) (eq. 18 for constant a), b at the midpoint the
mean of the ends, and beta, beta' and beta'' at the midpoint from the nodes. The travel time
T = sum 2 ds / (sqrt b[i] + sqrt b[i+1]) is exact for that constant acceleration. Every
variable is scaled to order 1 (model notes 6): b by v_ref^2, torques by T_max, the nose
force by F_yf,max, sqrt(b) by v_ref. The efforts see b through the interval means and the
accelerations; a tiny total variation of a (SMOOTHING) picks the smooth optimum among
near-equal ones.
"""

from __future__ import annotations

import time
import warnings

import cvxpy as cp
import numpy as np

from taxi_planner.route.operators import (
    interval_derivative_matrix,
    interval_second_derivative_matrix,
    midpoints,
)
from taxi_planner.route.schedule import rest_nodes
from taxi_planner.solve.clarabel_backend import options
from taxi_planner.solve.problem import (
    BETA_MAX,
    DEADLINE_WEIGHT,
    LIMIT_WEIGHT,
    REVERSAL_ROW_SHARE,
    SMOOTHING,
    LimitRows,
    Request,
    Solution,
    failed,
)


def _rotated_soc(x, y, *z) -> cp.Constraint:
    """Elementwise sum(z_k^2) <= x * y with x, y >= 0, as ||(2 z, x - y)|| <= x + y."""
    return cp.SOC(x + y, cp.vstack([2 * zk for zk in z] + [x - y]), axis=0)


def power_caps(request: Request) -> list[tuple[np.ndarray, np.ndarray]]:
    """|T| <= c0 - k b (N m) per node for the left and the right wheel: (c0, k) each.

    The power line (28), T_max - k_P (b - b_P), where tangent_at is None. Else the tangents
    of the exact limit (12), |T| <= P_max R_R / (w sqrt b) with the wheel's speed factor
    w = 1 -/+ a kappa (its floor 0.05), at tangent_at or at the wheel's knee
    (P_max R_R / (w T_max))^2 if that is higher; T_max (no slope) at the nodes at rest."""
    grid, params = request.grid, request.params
    mo, ac, n = params.motor, params.aircraft, grid.n_points
    if request.tangent_at is None:
        line = (np.full(n, mo.torque_max + mo.power_slope * mo.power_knee),
                np.full(n, mo.power_slope))
        return [line, line]
    rest = rest_nodes(grid, params.planner)
    caps = []
    for factor in (1 - ac.half_track * grid.curvature, 1 + ac.half_track * grid.curvature):
        pr = mo.power_max * ac.wheel_radius / np.maximum(factor, 0.05)
        point = np.maximum(request.tangent_at, (pr / mo.torque_max) ** 2)
        slope = 0.5 * pr * point**-1.5  # -d/db of pr / sqrt(b) at the point
        top = pr / np.sqrt(point) + slope * point
        top[rest], slope[rest] = mo.torque_max, 0.0
        caps.append((top, slope))
    return caps


class _Eq33:
    """Eq. (33) of one request in cvxpy: its variables, constraints and elastic slacks."""

    def __init__(self, request: Request) -> None:
        self.r = request
        grid, params = request.grid, request.params
        self.n, self.m, self.ds = grid.n_points, grid.n_points - 1, grid.ds
        self.v_ref = float(np.max(grid.speed_limit))
        self.b_ref = self.v_ref**2
        self.t_ref, self.f_ref = params.motor.torque_max, params.aircraft.nose_force_max
        n, m = self.n, self.m
        self.bt = cp.Variable(n, name="b")  # b / v_ref^2 at the nodes
        self.tl, self.tr = cp.Variable(m, name="T_l"), cp.Variable(m, name="T_r")  # T / T_max
        self.f = cp.Variable(m, name="F_yf")  # F_yf / F_yf,max
        self.c = cp.Variable(n, name="sqrt_b")  # c <= sqrt(b) / v_ref
        self.d = cp.Variable(m, name="inv_speed")  # d >= v_ref / (sqrt b_i + sqrt b_i+1)
        self.b = self.b_ref * self.bt
        # eq. (18) per interval, exactly: constant a over the interval, b_mid the ends' mean
        self.a = cp.multiply(self.b_ref / (2 * self.ds), self.bt[1:] - self.bt[:-1])
        self.sigma = (cp.Variable(m, nonneg=True, name="slack")
                      if request.elastic is not None else 0.0)
        self.free = request.effort.D_beta is not None
        if self.free:
            self.beta = cp.Variable(n, name="beta")  # at the nodes
            self.beta_mid = midpoints(self.beta)
            self.dbeta = interval_derivative_matrix(grid.s) @ self.beta
            self.ddbeta = interval_second_derivative_matrix(grid.s) @ self.beta
        self.limits = request.limits or LimitRows()
        self.cons: list[cp.Constraint] = []
        self.slacks: dict[str, cp.Variable] = {}

    def slack(self, name: str, size: int) -> cp.Variable:
        self.slacks[name] = cp.Variable(size, nonneg=True, name=f"slack_{name}")
        return self.slacks[name]

    def effort(self, col: int, b_at=None):
        """Effort col (T_l, T_r in N m, F_yf in N) per interval through the effort map."""
        e = self.r.effort
        b_at = midpoints(self.b) if b_at is None else b_at
        out = cp.multiply(e.A[:, col], self.a) + cp.multiply(e.B[:, col], b_at) + e.C[:, col]
        if self.free:
            out = (out + cp.multiply(e.D_beta[:, col], self.beta_mid)
                   + cp.multiply(e.D_dbeta[:, col], self.dbeta)
                   + cp.multiply(e.D_ddbeta[:, col], self.ddbeta))
        return out

    def efforts_and_bounds(self) -> None:
        """Eqs. (23)-(25), (34) with the boundary speeds, (11), the nose-gear bound (at both
        ends' b with a prescribed sideslip, on the held force with the free one), the
        hold-short stops and the sideslip's bounds."""
        r, pl, grid = self.r, self.r.params.planner, self.r.grid
        bt, c = self.bt, self.c
        self.cons += [
            self.tl == self.effort(0) / self.t_ref,  # eqs. (23)-(25), each by its bound
            self.tr == self.effort(1) / self.t_ref,
            self.f == self.effort(2) / self.f_ref,
            bt <= grid.speed_limit**2 / self.b_ref,  # eq. (34)
            bt[0] == pl.start_speed**2 / self.b_ref,
            bt[-1] == pl.end_speed**2 / self.b_ref,
            cp.abs(self.tl) <= 1 + self.sigma, cp.abs(self.tr) <= 1 + self.sigma,  # eq. (11)
        ]
        self.cons += ([cp.abs(self.f) <= 1 + self.sigma] if self.free else
                      [cp.abs(self.effort(2, end) / self.f_ref) <= 1 + self.sigma
                       for end in (self.b[:-1], self.b[1:])])
        rest = rest_nodes(grid, pl)
        moving = np.setdiff1d(np.arange(self.n), rest)
        if rest.size:  # hold-short stops: v = 0 there; c = 0 where at rest
            self.cons += [bt[grid.stops] == 0, c[rest] == 0]
        # eq. (30) epigraphs: c^2 <= b (where it moves), d (c_i + c_i+1) >= 1
        self.cons += [_rotated_soc(bt[moving], np.ones(moving.size), c[moving]),
                      _rotated_soc(self.d, c[:-1] + c[1:], np.ones(self.m))]
        if self.free:
            self.cons += [cp.abs(self.beta) <= BETA_MAX,
                          cp.abs(self.beta - r.beta_hat) <= r.beta_trust]

    def power(self) -> None:
        """The power caps (28) or (12) at both ends' b of each interval, per wheel."""
        for tt, (c0, k) in zip((self.tl, self.tr), power_caps(self.r)):
            cap = (c0 - cp.multiply(k, self.b)) / self.t_ref
            self.cons += [cp.abs(tt) <= cap[:-1] + self.sigma, cp.abs(tt) <= cap[1:] + self.sigma]

    def time_and_drive_fuel(self):
        """Eq. (30), the travel time with the stops' dwells, and the drive fuel of (32)."""
        grid, ac, apu = self.r.grid, self.r.params.aircraft, self.r.params.apu
        travel_time = 2 * (self.ds @ self.d) / self.v_ref
        if grid.dwell is not None:
            travel_time = travel_time + float(grid.dwell.sum())
        drive_fuel = cp.Constant(0.0)
        if self.r.epsilon < 1:
            pos_l, pos_r = cp.Variable(self.m, nonneg=True), cp.Variable(self.m, nonneg=True)
            self.cons += [pos_l >= self.tl, pos_r >= self.tr]
            # eq. (32): c_1 / R_R * integral of (T_l^+ + T_r^+) ds, exact for held torques
            drive_fuel = (apu.fuel_per_watt * self.t_ref / ac.wheel_radius
                          * (self.ds @ (pos_l + pos_r)))
        return travel_time, drive_fuel

    def heat(self):
        """The interval heats dt T^2 (by heat_scale ds), the budget (29) and the temperature
        rows (13); returns the heats' sums (N^2 m^2 s) where there is a budget, else None."""
        r, mo, n = self.r, self.r.params.motor, self.n
        heat_scale = self.t_ref**2 / self.v_ref
        if r.heat_limit is None and self.limits.thermal is None:
            return None
        heats = []  # g (c_i + c_i+1) >= 2 T^2: dt T^2 = heat_scale ds g
        for tt in (self.tl, self.tr):
            g = cp.Variable(self.m)
            self.cons.append(_rotated_soc(g, self.c[:-1] + self.c[1:], np.sqrt(2) * tt))
            heats.append(g)
        sums = None
        if r.heat_limit is not None:  # eq. (29)
            sums = [heat_scale * (self.ds @ g) for g in heats]
            self.cons += [(heat_scale / r.heat_limit) * (self.ds @ g) <= 1 for g in heats]
        if self.limits.thermal is not None:  # eq. (13), theta over ambient by the span
            decay, gain = self.limits.thermal.decay, self.limits.thermal.gain
            span = mo.temperature_max - mo.ambient_temperature
            rise = self.slack("temperature", n)
            for g in heats:
                theta = cp.Variable(n)
                self.cons += [theta[0] == (mo.start_temperature - mo.ambient_temperature) / span,
                              theta[1:] >= cp.multiply(decay, theta[:-1]) + cp.multiply(
                                  mo.heat_coefficient * heat_scale / span * gain * self.ds, g),
                              theta <= 1 + rise]
        return sums

    def rates_and_steering(self) -> None:
        """The jerk and start-jerk rows, the steering angle (4) and its rate."""
        ac, pl, m, lim = self.r.params.aircraft, self.r.params.planner, self.m, self.limits
        gap0 = gap_rel = None
        if lim.dt_tangent is not None and m > 1:
            tan = lim.dt_tangent
            dt_tan = tan.dt + (cp.multiply(tan.slope_start, self.b[:-1] - tan.b[:-1])
                               + cp.multiply(tan.slope_end, self.b[1:] - tan.b[1:]))
            gap0 = midpoints(tan.dt)  # the time between neighbouring midpoints, its tangent
            gap_rel = cp.multiply(0.5 / gap0, dt_tan[:-1] + dt_tan[1:])
            if pl.jerk_max is not None:  # |a_k+1 - a_k| <= j_max gap
                self.cons.append(cp.abs(cp.diff(self.a)) / (pl.jerk_max * gap0)
                                 <= gap_rel + self.slack("jerk", m - 1))
            if pl.jerk_max is not None and lim.start_acceleration is not None:
                self.cons.append(cp.abs(self.a[:1] - lim.start_acceleration)
                                 / (pl.jerk_max * tan.dt[0] / 2)
                                 <= dt_tan[:1] / tan.dt[0] + self.slack("start_jerk", 1))
        st = lim.steering
        if st is None:
            return
        delta = st.angle + cp.multiply(st.d_force, self.f_ref * self.f - st.force)  # (4)
        if self.free:
            delta = (delta + cp.multiply(st.d_beta, self.beta_mid - st.beta)
                     + cp.multiply(st.d_dbeta, self.dbeta - st.dbeta))
        if ac.steering_angle_max is not None:
            self.cons.append(cp.abs(delta) / ac.steering_angle_max
                             <= 1 + self.slack("steering_angle", m))
        if ac.steering_rate_max is not None and gap0 is not None:
            self.cons.append(cp.abs(cp.diff(delta)) / (ac.steering_rate_max * gap0)
                             <= gap_rel + self.slack("steering_rate", m - 1))

    def reversals(self) -> None:
        """d (x_k+1 - x_k) >= -REVERSAL_ROW_SHARE of the bound on the rows' steps."""
        if self.limits.reversal is None:
            return
        for name, x, (steps, dirs) in zip(("reversal_nose_force", "reversal_torque"),
                                          (self.f, self.tr - self.tl), self.limits.reversal):
            if steps.size:
                self.cons.append(cp.multiply(dirs, x[steps + 1] - x[steps])
                                 >= -REVERSAL_ROW_SHARE - self.slack(name, steps.size))

    def idle_time(self, travel_time):
        """The APU's running time (s): to the take-off slot with a deadline at the end (the
        deadlines elastic), else the travel time; (arrival at k + the dwell before k) /
        T_k <= 1 + late_k at every deadline node k."""
        grid = self.r.grid
        if grid.deadline is None:
            return travel_time
        nodes = grid.deadline_nodes
        due = grid.deadline[nodes]
        arrival = cp.hstack([2 * (self.ds[:k] @ self.d[:k]) / self.v_ref for k in nodes])
        waited = np.concatenate([[0.0], np.cumsum(grid.dwell[:-1])]) if (
            grid.dwell is not None) else np.zeros(self.n)
        late = cp.Variable(nodes.size, nonneg=True, name="slack_deadline")
        self.cons.append(cp.multiply(1 / due, arrival + waited[nodes]) <= 1 + late)
        self.late = late
        if nodes[-1] != self.n - 1:
            return travel_time
        return (late[-1] + 1.0) * float(grid.deadline[-1])


def _solution(eq: _Eq33, problem: cp.Problem, objective, travel_time, drive_fuel, heat_sums,
              setup: float) -> Solution:
    """The Solution of a solved problem (status optimal or optimal_inaccurate)."""
    stats = problem.solver_stats
    heat = tuple(float(h.value) for h in heat_sums) if heat_sums else (np.nan, np.nan)
    return Solution(
        status=problem.status, objective=float(objective.value), b=eq.b.value, a=eq.a.value,
        torque_l=eq.t_ref * eq.tl.value, torque_r=eq.t_ref * eq.tr.value,
        nose_force=eq.f_ref * eq.f.value, travel_time=float(travel_time.value),
        drive_fuel=float(drive_fuel.value), heat=heat,
        solve_time=float(stats.solve_time or 0.0), setup_time=setup,
        slack=None if eq.r.elastic is None else np.maximum(eq.sigma.value, 0.0),
        beta=eq.beta.value if eq.free else None,
        limit_slack={k: np.maximum(v.value, 0.0) for k, v in eq.slacks.items()},
        backend="cvxpy")


def solve(request: Request) -> Solution:
    """Eq. (33) of the request, by cvxpy and Clarabel at the request's solver settings."""
    t0 = time.perf_counter()
    e, n = request.effort, request.grid.n_points
    coefficients = [e.A, e.B, e.C, e.D_beta, e.D_dbeta, e.D_ddbeta]
    if not all(np.all(np.isfinite(c)) for c in coefficients if c is not None):
        return failed(status="invalid_data", n=n, solve_time=0.0,
                      setup_time=time.perf_counter() - t0)
    eq = _Eq33(request)
    eq.efforts_and_bounds()
    eq.power()
    travel_time, drive_fuel = eq.time_and_drive_fuel()
    heat_sums = eq.heat()
    eq.rates_and_steering()
    eq.reversals()
    idle_time = eq.idle_time(travel_time)
    apu, eps, grid = request.params.apu, request.epsilon, request.grid
    fuel = apu.idle_fuel_flow * idle_time + drive_fuel  # eq. (32), idling to the slot
    objective = eps * travel_time + (1 - eps) * fuel  # eq. (33)
    cost_scale = (eps + (1 - eps) * apu.idle_fuel_flow) * float(
        (grid.s[-1] - grid.s[0]) / eq.v_ref)  # the cost of a plan at v_ref
    penalty = request.elastic * cp.sum(eq.sigma) if request.elastic is not None else 0.0
    penalty = penalty + LIMIT_WEIGHT * sum(cp.sum(v) for v in eq.slacks.values())
    if grid.deadline is not None:
        penalty = penalty + DEADLINE_WEIGHT * cp.sum(eq.late)
        eq.slacks["deadline"] = eq.late
    smoothing = SMOOTHING * cp.norm1(cp.diff(eq.a)) if eq.m > 1 else 0.0
    problem = cp.Problem(cp.Minimize(objective / cost_scale + smoothing + penalty), eq.cons)
    try:
        with warnings.catch_warnings():  # the status is handled below; no stray warnings
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL, verbose=False, **options(request.params.solver))
    except cp.error.SolverError:
        return failed(status="solver_error", n=n, solve_time=0.0,
                      setup_time=time.perf_counter() - t0)
    spent = float(problem.solver_stats.solve_time or 0.0)
    setup = time.perf_counter() - t0 - spent
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return failed(status=problem.status, n=n, solve_time=spent, setup_time=setup)
    return _solution(eq, problem, objective, travel_time, drive_fuel, heat_sums, setup)


def plan_with_reference(monkeypatch) -> None:
    """Every convex solve of the planner (plan.sequential's and the diagnosis's) by this
    reference model, for the rest of the test (or monkeypatch context)."""
    monkeypatch.setattr("taxi_planner.plan.sequential.solve", solve)
    monkeypatch.setattr("taxi_planner.solve.diagnose.solve", solve)
