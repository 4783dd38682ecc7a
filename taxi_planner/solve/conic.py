"""Eq. (33) as plain conic data: min q^T x s.t. A x + s = b, s in K, built with scipy.sparse.

The same problem as cvxpy_backend.solve (its docstring: the staggered discretisation, the
scaling of model notes 6), with the equalities eliminated by substitution, so that the
cone K is only a nonnegative orthant and second-order cones:
- the efforts T_l, T_r, F_yf are affine in (b, beta) through the effort map, eqs. (23)-(25);
- b at the first and last node is fixed by the boundary speeds (and so is the epigraph
  variable of sqrt b there, tight at the optimum), theta at the first node by the start
  temperature.
The variables are b at the interior nodes, the free sideslip beta, the epigraph variables
(sqrt b, the inverse interval speed, the interval heats, theta, the positive torque parts,
|diff a| of the smoothing term) and the slacks; `ConicProblem.layout` names their index slices.
Any conic solver that takes nonnegative and second-order cones can solve it (clarabel_backend).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..model.vehicle import EffortMap
from ..route.operators import (
    interval_derivative_matrix,
    interval_second_derivative_matrix,
    midpoints,
)
from .affine import Affine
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


@dataclass(frozen=True)
class ConicProblem:
    """min q^T x  s.t.  A x + s = b,  s in K = R+^n_nonneg x SOC(soc_dims[0]) x SOC(...) ...

    q: (n_var,) objective; A: (n_rows, n_var) scipy.sparse csc; b: (n_rows,).
    Rows in cone order: the first n_nonneg rows are nonnegative (s >= 0), then each
    second-order cone's rows contiguous, soc_dims[k] of them, the first its "t":
    s = (t, u), ||u|| <= t. There are no equality rows.
    layout: variable family -> its slice of x (unpack); every family is scaled to order 1.
    """

    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_nonneg: int
    soc_dims: tuple[int, ...]
    layout: dict[str, slice]

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """x split into its variable families."""
        return {name: x[where] for name, where in self.layout.items()}


@dataclass(frozen=True)
class Readout:
    """The quantities of a Solution as affine functions of the variables (SI units)."""

    quantities: dict[str, Affine]
    limit_names: tuple[str, ...]
    elastic: bool
    free: bool
    heat: bool

    def solution(self, problem: ConicProblem, x: np.ndarray, status: str, solve_time: float,
                 setup_time: float) -> Solution:
        """The Solution at the solver's x (status optimal or optimal_inaccurate)."""
        families = problem.unpack(x)

        def get(name: str) -> np.ndarray:
            return self.quantities[name].value(x)

        heat = (float(get("heat_l")[0]), float(get("heat_r")[0])) if self.heat else (
            np.nan, np.nan)
        return Solution(
            status=status, objective=float(get("objective")[0]), b=get("b"), a=get("a"),
            torque_l=get("torque_l"), torque_r=get("torque_r"), nose_force=get("nose_force"),
            travel_time=float(get("travel_time")[0]), drive_fuel=float(get("drive_fuel")[0]),
            heat=heat, solve_time=solve_time, setup_time=setup_time,
            slack=np.maximum(get("sigma"), 0.0) if self.elastic else None,
            beta=get("beta") if self.free else None,
            limit_slack={k: np.maximum(families[f"slack_{k}"], 0.0) for k in self.limit_names})


def valid_effort_map(effort: EffortMap) -> bool:
    """All the effort map's coefficients are finite."""
    coefficients = [effort.A, effort.B, effort.C, effort.D_beta, effort.D_dbeta, effort.D_ddbeta]
    return all(np.all(np.isfinite(c)) for c in coefficients if c is not None)


class _Builder:
    """Variables (in layout order) and cone rows, each row an Affine expression."""

    def __init__(self) -> None:
        self.layout: dict[str, slice] = {}
        self.width = 0
        self.nonneg_rows: list[Affine] = []
        self.socs: list[tuple[Affine, ...]] = []

    def variable(self, name: str, size: int, nonneg: bool = False) -> Affine:
        self.layout[name] = slice(self.width, self.width + size)
        x = Affine.variable(self.width, size)
        self.width += size
        if nonneg:
            self.nonneg(x)
        return x

    def nonneg(self, *rows: Affine) -> None:
        """rows >= 0 elementwise."""
        self.nonneg_rows.extend(rows)

    def abs_le(self, x: Affine, bound) -> None:
        """|x| <= bound elementwise."""
        self.nonneg(bound - x, bound + x)

    def rotated_soc(self, x: Affine, y: Affine, z: Affine) -> None:
        """z^2 <= x y with x, y >= 0, elementwise, as ||(2 z, x - y)|| <= x + y."""
        self.socs.append((x + y, 2 * z, x - y))

    def problem(self, objective: Affine) -> ConicProblem:
        """The cone rows in order (nonnegative, then each cone's rows contiguous) as
        A x + s = b: s = G x + h in K is A = -G, b = h. One concatenation of the triplets."""
        parts, rows, consts, soc_dims = [], [], [], []
        start = 0
        for part in self.nonneg_rows:
            parts.append(part)
            rows.append(part.row + start)
            consts.append(part.const)
            start += part.rows
        n_nonneg = start
        for cone in self.socs:  # cone k's rows (t_k, u1_k, u2_k), one cone per row k
            dim, count = len(cone), cone[0].rows
            for j, part in enumerate(cone):
                parts.append(part)
                rows.append(part.row * dim + (start + j))
            consts.append(np.column_stack([part.const for part in cone]).ravel())
            soc_dims += [dim] * count
            start += dim * count
        a_matrix = sp.csc_matrix(
            (-np.concatenate([p.val for p in parts]),
             (np.concatenate(rows), np.concatenate([p.col for p in parts]))),
            shape=(start, self.width))
        return ConicProblem(q=objective.matrix(self.width).toarray().ravel(), A=a_matrix,
                            b=np.concatenate(consts), n_nonneg=n_nonneg,
                            soc_dims=tuple(soc_dims), layout=dict(self.layout))


def _pinned(var: Affine, n: int, first: float, last: float | None = None,
            zeros: np.ndarray | None = None) -> Affine:
    """A node vector of n entries: first (and last, and those at zeros: 0) fixed, the others
    the entries of var."""
    inner = np.arange(1, n - (last is not None))
    if zeros is not None:
        inner = np.setdiff1d(inner, zeros)
    embed = sp.csr_matrix((np.ones(inner.size), (inner, np.arange(inner.size))),
                          shape=(n, inner.size))
    const = np.zeros(n)
    const[0] = first
    if last is not None:
        const[-1] = last
    return embed @ var + const


def _abs_le_where(cones: _Builder, x: Affine, bound, rows: np.ndarray) -> None:
    """|x| <= bound on the rows where `rows` is true (bound a number, or an Affine of x's
    rows)."""
    at = np.flatnonzero(rows)
    if at.size:
        cones.abs_le(x[at], bound if np.isscalar(bound) else bound[at])


def build(request: Request) -> tuple[ConicProblem, Readout]:
    """Eq. (33) of the request as conic data, and how to read its Solution."""
    grid, effort, params = request.grid, request.effort, request.params
    epsilon, heat_limit, tangent_at = request.epsilon, request.heat_limit, request.tangent_at
    elastic, beta_hat, beta_trust = request.elastic, request.beta_hat, request.beta_trust
    limits = request.limits
    ac, mo, apu, pl = params.aircraft, params.motor, params.apu, params.planner
    n, ds = grid.n_points, grid.ds
    v_ref = float(np.max(grid.speed_limit))
    b_ref, t_ref, f_ref = v_ref**2, mo.torque_max, ac.nose_force_max
    m = n - 1  # intervals: the efforts are held over each
    cones = _Builder()
    ones = np.ones(m)

    # b / v_ref^2 at the nodes, the ends fixed by the boundary speeds, the hold-short stops 0
    stops = grid.stops
    zeros = stops if stops.size else None
    ends = pl.start_speed**2 / b_ref, pl.end_speed**2 / b_ref
    bt = _pinned(cones.variable("b", n - 2 - stops.size), n, *ends, zeros)
    free = effort.D_beta is not None
    if free:
        beta = cones.variable("beta", n)  # at the nodes
    # c <= sqrt(b) / v_ref, tight at the optimum (the time needs it): sqrt(b) at the fixed ends
    # and 0 at the stops (a node at rest has c = 0 exactly, not to the cone's tolerance, which
    # would show in its intervals' times)
    c = _pinned(cones.variable("c", n - 2 - stops.size), n, *np.sqrt(ends), zeros)
    d = cones.variable("d", m)  # d >= v_ref / (sqrt b_i + sqrt b_i+1)
    sigma = cones.variable("sigma", m, nonneg=True) if elastic is not None else 0.0
    b = b_ref * bt
    # eq. (18) per interval, exactly: constant a over the interval, b_mid the ends' mean
    a = (b_ref / (2 * ds)) * bt.diff()
    b_mid = midpoints(b)
    if free:
        beta_mid = midpoints(beta)
        dbeta = interval_derivative_matrix(grid.s) @ beta
        ddbeta = interval_second_derivative_matrix(grid.s) @ beta

    def affine(col: int, b_at: Affine = b_mid) -> Affine:
        out = effort.A[:, col] * a + effort.B[:, col] * b_at + effort.C[:, col]
        if free:
            out = (out + effort.D_beta[:, col] * beta_mid + effort.D_dbeta[:, col] * dbeta
                   + effort.D_ddbeta[:, col] * ddbeta)
        return out

    # eqs. (23)-(25) through the effort map at the interval midpoints, scaled by the bounds
    tl, tr, f = (affine(col).compact() / bound for col, bound in enumerate((t_ref, t_ref, f_ref)))
    # eq. (34) speed limits
    cones.nonneg(grid.speed_limit**2 / b_ref - bt)
    # the power limit's caps per wheel, c0 - k b at each node (N m; eq. 28 or the tangents of
    # eq. 12), and where they make a row redundant: b lies in [0, speed limit^2] at every
    # node, and a cap falls with b, so where the cap at the node's speed limit is at least
    # T_max the torque bound (11) implies that node's cap rows, and where the cap at
    # standstill is below T_max at one end of an interval that end's cap rows imply the
    # interval's torque bound. Either is left out: the same feasible set with fewer rows
    # (about 10 % of a default-model problem's), and the two never leave out each other.
    caps = power_caps(grid, params, tangent_at)
    # eq. (11) torque bounds (elastic: plus slack)
    for effort_row, (c0, _) in zip((tl, tr), caps):
        _abs_le_where(cones, effort_row, 1 + sigma, np.minimum(c0[:-1], c0[1:]) >= t_ref)
    # the nose-gear bound. The force is held over the interval at its midpoint state (eqs.
    # 23-25). With a prescribed sideslip (the paper's zero) the force the interval's
    # curvature needs is exactly affine in b (v^2), so the bound at both ends' b holds it at
    # every speed the interval passes through, as the power limit is below; at the midpoint
    # alone an interval could be entered faster than its curvature allows. Both ends also
    # make every row monotone in speed, which reach.py needs. With the free sideslip that
    # slope in b is the linearisation's, and the bound stays on the held (midpoint) force,
    # where the sequential loop checks eqs. (23)-(25) with the exact model.
    for end in ((b_mid,) if free else (b[:-1], b[1:])):
        cones.abs_le(affine(2, end).compact() / f_ref, 1 + sigma)
    # eq. (30) epigraphs: c^2 <= b, d (c_i + c_i+1) >= 1
    if stops.size:
        moving = np.setdiff1d(np.arange(1, n - 1), stops)
        cones.rotated_soc(bt[moving], Affine.constant(np.ones(moving.size)), c[moving])
    else:
        cones.rotated_soc(bt[1:-1], Affine.constant(np.ones(n - 2)), c[1:-1])
    c_sum = c[:-1] + c[1:]
    cones.rotated_soc(d, c_sum, Affine.constant(ones))
    if free:  # |beta| <= BETA_MAX and |beta - beta_hat| <= beta_trust, as one interval
        cones.nonneg(beta - np.maximum(beta_hat - beta_trust, -BETA_MAX),
                     np.minimum(beta_hat + beta_trust, BETA_MAX) - beta)
    # the power limit holds at both ends' speeds of each interval: for a torque held over the
    # interval that is the whole interval (the speed is monotone in it). Eq. (28), the power
    # line, applied to driving and braking as in (33); or eq. (12) with the wheel speeds
    # (1 -/+ a kappa) v / R_R, as tangents at tangent_at (problem.power_tangent)
    for tt, (c0, k) in zip((tl, tr), caps):
        cap = (c0 - k * b) / t_ref
        needed = c0 - k * grid.speed_limit**2 < t_ref
        _abs_le_where(cones, tt, cap[:-1] + sigma, needed[:-1])
        _abs_le_where(cones, tt, cap[1:] + sigma, needed[1:])

    travel_time = (2 / v_ref) * d.dot(ds)  # eq. (30)
    if grid.dwell is not None:  # the stops' dwells, a constant
        travel_time = travel_time + float(grid.dwell.sum())
    drive_fuel = Affine.constant(np.zeros(1))
    if epsilon < 1:
        pos_l = cones.variable("pos_l", m, nonneg=True)
        pos_r = cones.variable("pos_r", m, nonneg=True)
        cones.nonneg(pos_l - tl, pos_r - tr)
        # eq. (32): c_1 / R_R * integral of (T_l^+ + T_r^+) ds, exact for held torques
        drive_fuel = (apu.fuel_per_watt * t_ref / ac.wheel_radius) * (pos_l + pos_r).dot(ds)
    limits = limits or LimitRows()
    heat_scale = t_ref**2 / v_ref
    quantities: dict[str, Affine] = {}
    heats: list[Affine] = []
    if heat_limit is not None or limits.thermal is not None:
        # the heat of each interval, dt T^2 = 2 ds T^2 / (sqrt b_i + sqrt b_i+1), is
        # heat_scale * ds * g with g * (c_i + c_i+1) >= 2 T^2
        for side, tt in (("l", tl), ("r", tr)):
            g = cones.variable(f"g_{side}", m)
            cones.rotated_soc(g, c_sum, np.sqrt(2) * tt)
            heats.append(g)
    if heat_limit is not None:
        # eq. (29): the sum of the interval heats, row scaled to order 1
        for side, g in zip("lr", heats):
            quantities[f"heat_{side}"] = heat_scale * g.dot(ds)
            cones.nonneg(1 - (heat_scale / heat_limit) * g.dot(ds))
    slacks: dict[str, Affine] = {}

    def slack(name: str, size: int) -> Affine:
        slacks[name] = cones.variable(f"slack_{name}", size, nonneg=True)
        return slacks[name]

    if limits.thermal is not None:
        # eq. (13) per interval, theta in units of (theta_max - theta_amb) above ambient:
        # theta_k+1 >= decay theta_k + k_h gain heat_k. Exact where it is tight, and theta is
        # only bounded from above, so any feasible theta bounds the true temperature.
        decay, gain = limits.thermal.decay, limits.thermal.gain
        span = mo.temperature_max - mo.ambient_temperature
        rise = slack("temperature", n)
        for side, g in zip("lr", heats):
            theta = _pinned(cones.variable(f"theta_{side}", n - 1), n,
                            (mo.start_temperature - mo.ambient_temperature) / span)
            cones.nonneg(theta[1:] - decay * theta[:-1]
                         - (mo.heat_coefficient * heat_scale / span * gain * ds) * g,
                         1 + rise - theta)
    if limits.dt_tangent is not None and m > 1:
        tangent = limits.dt_tangent
        dt0, g_lo, g_hi, b_hat = tangent.dt, tangent.slope_start, tangent.slope_end, tangent.b
        # the time between neighbouring intervals' midpoints, (dt_k + dt_k+1) / 2, by the
        # tangent of the interval times (a lower bound, so every rate bound below is
        # conservative), as a fraction of its value at b_hat
        dt_tan = dt0 + g_lo * (b[:-1] - b_hat[:-1]) + g_hi * (b[1:] - b_hat[1:])
        gap0 = midpoints(dt0)
        gap_rel = (0.5 / gap0) * (dt_tan[:-1] + dt_tan[1:])
        if pl.jerk_max is not None:  # |a_k+1 - a_k| <= j_max * gap
            cones.abs_le(a.diff() / (pl.jerk_max * gap0), gap_rel + slack("jerk", m - 1))
        if pl.jerk_max is not None and limits.start_acceleration is not None:
            # continuity with the start state: |a_0 - a0| <= j_max dt_0 / 2
            cones.abs_le((a[:1] - limits.start_acceleration) / (pl.jerk_max * dt0[0] / 2),
                         dt_tan[:1] / dt0[0] + slack("start_jerk", 1))
    if limits.steering is not None:
        st = limits.steering
        delta0, d_force, d_beta, d_dbeta = st.angle, st.d_force, st.d_beta, st.d_dbeta
        force0, beta0, dbeta0 = st.force, st.beta, st.dbeta
        delta = delta0 + d_force * (f_ref * f - force0)  # eq. (4) linearised
        if free:
            delta = delta + d_beta * (beta_mid - beta0) + d_dbeta * (dbeta - dbeta0)
        if ac.steering_angle_max is not None:
            cones.abs_le(delta / ac.steering_angle_max, 1 + slack("steering_angle", m))
        if ac.steering_rate_max is not None and limits.dt_tangent is not None and m > 1:
            cones.abs_le(delta.diff() / (ac.steering_rate_max * gap0),
                         gap_rel + slack("steering_rate", m - 1))
    if limits.reversal is not None:
        # d (x_k+1 - x_k) >= -10 % of the bound on the steps of earlier reversals
        # (model.flyability.reversal_rows); scaled, the bound is 1
        for name, x, (steps, dirs) in zip(("reversal_nose_force", "reversal_torque"),
                                          (f, tr - tl), limits.reversal):
            if steps.size:
                cones.nonneg(dirs * (x[steps + 1] - x[steps]) + REVERSAL_ROW_SHARE
                             + slack(name, steps.size))
    if grid.deadline is not None:  # required arrival times, elastic (DEADLINE_WEIGHT)
        rows, bound = deadline_rows(grid, v_ref)
        late = slack("deadline", bound.size)
        cones.nonneg(bound + late - rows @ d)
        idle_time = idle_time_to_slot(grid, travel_time, late[bound.size - 1:])
    else:
        idle_time = travel_time
    fuel = apu.idle_fuel_flow * idle_time + drive_fuel  # eq. (32), idling to the slot
    objective = epsilon * travel_time + (1 - epsilon) * fuel  # eq. (33)
    # objective scale: the cost of a plan at v_ref
    t_nominal = float((grid.s[-1] - grid.s[0]) / v_ref)
    cost_scale = (epsilon + (1 - epsilon) * apu.idle_fuel_flow) * t_nominal
    scaled = objective / cost_scale
    if elastic is not None:
        scaled = scaled + elastic * sigma.total()
    for name, rows in slacks.items():
        weight = DEADLINE_WEIGHT if name == "deadline" else LIMIT_WEIGHT
        scaled = scaled + weight * rows.total()
    if m > 1:
        # a tiny total variation of a picks the smooth optimum (cvxpy_backend.solve):
        # |diff a| <= u, SMOOTHING * sum u
        u = cones.variable("abs_da", m - 1)
        cones.abs_le(a.diff(), u)
        scaled = scaled + SMOOTHING * u.total()
    quantities.update(objective=objective, b=b, a=a, torque_l=t_ref * tl, torque_r=t_ref * tr,
                      nose_force=f_ref * f, travel_time=travel_time, drive_fuel=drive_fuel)
    if elastic is not None:
        quantities["sigma"] = sigma
    if free:
        quantities["beta"] = beta
    readout = Readout(quantities, tuple(slacks), elastic is not None, free,
                      heat_limit is not None)
    return cones.problem(scaled), readout


# a conic solver: (status as cvxpy names it, x, its own solve time in s) for a ConicProblem
ConicSolver = Callable[[ConicProblem], tuple[str, np.ndarray, float]]


def solve_with(conic_solver: ConicSolver, request: Request) -> Solution:
    """Eq. (33) of the request by a conic solver on build's data (SI units). setup_time is
    the build, solve_time the solver's own."""
    t0 = time.perf_counter()
    n = request.grid.n_points
    if not valid_effort_map(request.effort):
        return failed(status="invalid_data", n=n, solve_time=0.0,
                      setup_time=time.perf_counter() - t0)
    problem, readout = build(request)
    setup = time.perf_counter() - t0
    status, x, solve_time = conic_solver(problem)
    if status not in ("optimal", "optimal_inaccurate"):
        return failed(status=status, n=n, solve_time=solve_time, setup_time=setup)
    return readout.solution(problem, x, status, solve_time, setup)
