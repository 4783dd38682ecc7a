"""The sequential convex loop: eq. (33) solved again and again at a moving linearisation
point until its answer is consistent with the exact model and every limit holds.

One solve for the paper's model with the power line (28) and no flyability limits.
Otherwise sequential convex programming, each solve convex and globally optimal for its data:
- power `exact`: each solve replaces eq. (12) by its tangents at the previous speeds
  (convex-concave procedure: every solve respects (12));
- cornering `sideslip`: beta is a variable; the main-gear force is linearised in (beta, beta')
  around the previous solve's beta (the first from a steady-turn design,
  sideslip.sideslip_from_speeds), within a trust region, and the small product terms use the
  previous beta. These solves are elastic (bounds may be exceeded at an exact L1 penalty),
  and a plan is accepted only with zero slack;
- the temperature limit (13) with cooling factors from the previous interval times, the
  steering angle (4) linearised at the previous nose force and sideslip (the temperature rows
  from the first iterate within THERMAL_MARGIN of the limit on), and the rate limits
  (steering rate, jerk) against the tangent of the interval times at the previous speeds
  (LimitRows; all elastic, accepted only with zero slack);
- zero effort reversals (flyability.reversals of F_yf and T_r - T_l): a reversal is not a
  convex condition, so each iterate's reversals give rows that rule them out
  (flyability.reversal_rows), kept for every later solve, and an iterate with a reversal is
  not accepted.
The loop settles when the objective changes by less than SEQ_TOL (relative), the slack is
zero, there is no reversal, (sideslip) eqs. (23)-(25) hold with the exact model to
RESIDUAL_TOL and every limit holds when recomputed exactly (verify.exact_limits).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..model import vehicle as model
from ..model.flyability import reversal_rows
from ..model.sideslip import (
    START_ACCELERATION,
    initial_speeds,
    interval_sideslip,
    sideslip_from_speeds,
)
from ..params import Params
from ..route.geometry import Grid
from ..route.operators import midpoints
from ..route.schedule import rest_nodes
from ..solve.backends import solve
from ..solve.problem import (
    BETA_TRUST,
    CoolingRows,
    LimitRows,
    Request,
    Solution,
    SteeringRows,
    TimeTangent,
)
from .verify import RESIDUAL_TOL, dynamics_error, exact_limits, limit_problems
from .warm import ReversalRows, Seed

SEQ_TOL = 1e-4  # relative objective change that ends the sequential iteration
SEQ_MAX_ITER = 40
RELAX_AFTER = 4  # from this iteration on, the linearisation point is under-relaxed
RELAXATION = 0.5  # the smallest relaxation factor (_aitken)
THERMAL_MARGIN = 0.1  # of the rise over ambient: the temperature rows enter this close
STALL_AFTER = 8  # a converged iterate that still needs limit slack from here on is infeasible
ELASTIC_WEIGHT = 100.0  # per unit of bound violation, in the scaled objective (about 1)
SLACK_TOL = 1e-6  # a sideslip plan is accepted only with slack below this
# solved: optimal, or Clarabel's AlmostSolved at its reduced tolerances (a 5e-5 gap, within
# SEQ_TOL; Params.solver); either way the answer is verified independently (verify)
SOLVED = ("optimal", "optimal_inaccurate")


@dataclass
class Point:
    """The linearisation point of the next solve, SI units.

    b (m^2/s^2 per node) and a (m/s^2 per interval): the speeds and accelerations the effort
    map is linearised at; beta (rad per node): the trust region's centre, and slip its
    interval sideslip, the effort map's; tangent (m^2/s^2 per node): where the power tangents
    (12) and the interval-time tangents of the limit rows are taken (None: at b, with the
    power line (28) in place of (12)); nose_force (N per interval): eq. (4)'s linearisation
    (None: the effort map's force at a and b).
    """

    b: np.ndarray
    a: np.ndarray
    beta: np.ndarray
    slip: model.Sideslip
    tangent: np.ndarray | None = None
    nose_force: np.ndarray | None = None


@dataclass
class Learnt:
    """What the loop keeps for every later solve: whether the temperature rows (13) are on
    (they enter once an iterate comes within THERMAL_MARGIN of the limit, and stay: an
    inactive constraint does not change a convex optimum, but it costs solve time), and
    the rows against reversals of F_yf and T_r - T_l."""

    thermal: bool = False
    reversal: ReversalRows = field(default_factory=lambda: (set(), set()))


@dataclass(frozen=True)
class LoopReport:
    """How the loop ended: its solves, the last changes of the objective (relative) and of
    beta (rad), whether it settled (stopped by the loop's test, or the one solve of the
    paper model), and the reversal rows it learnt (plan.warm.ReversalRows)."""

    iterations: int
    objective_change: float
    sideslip_change_rad: float
    settled: bool
    reversal_rows: ReversalRows

    def summary(self) -> dict[str, float]:
        """The loop's entries of a plan's summary."""
        return {"iterations": self.iterations, "objective_change": self.objective_change,
                "sideslip_change_rad": self.sideslip_change_rad}


@dataclass(frozen=True)
class LoopResult:
    """The loop's last answer (its solve and build times summed over every solve), the
    sideslip of that answer per interval, the effort map it was solved with, and the report."""

    solution: Solution
    slip: model.Sideslip
    effort: model.EffortMap
    report: LoopReport


def stop_speeds(grid: Grid, b: np.ndarray) -> np.ndarray:
    """b (m^2/s^2) brought down to 0 at the hold-short stops, at START_ACCELERATION into
    and out of each: a first guess that respects them."""
    for k in grid.stops:
        b = np.minimum(b, 2 * START_ACCELERATION * np.abs(grid.s - grid.s[k]))
    return b


def _near_thermal_limit(hottest: float, params: Params) -> bool:
    """The temperature rows are needed: the hottest motor (degC) within THERMAL_MARGIN."""
    mo = params.motor
    return params.planner.thermal_limit == "temperature" and hottest > (
        mo.temperature_max - THERMAL_MARGIN * (mo.temperature_max - mo.ambient_temperature))


def _seed_speeds(grid: Grid, params: Params, b: np.ndarray) -> np.ndarray:
    """A seed's b (m^2/s^2) within the grid's speed limits (34) and boundary conditions:
    the start and end speeds at the ends, 0 at the stops (stop_speeds)."""
    b = np.clip(b, 0.0, grid.speed_limit**2)
    b[0], b[-1] = params.planner.start_speed**2, params.planner.end_speed**2
    return stop_speeds(grid, b)


def _tangent_point(grid: Grid, params: Params, b: np.ndarray) -> np.ndarray:
    """b (m^2/s^2) as a tangent point: at least 1e-6, and 0 at the nodes at rest."""
    point = np.maximum(b, 1e-6)
    point[rest_nodes(grid, params.planner)] = 0.0
    return point


def first_point(grid: Grid, params: Params, seed: Seed | None) -> tuple[Point, Learnt]:
    """The first linearisation point and what is known before any solve.

    Cold: b from the speed limits, at most the steady-turn speeds where the loop runs
    (sideslip.initial_speeds), brought to 0 at the stops, a = 0, and beta the steady-turn
    design at b (sideslip model). From a seed (plan.warm.Seed, a previous plan's): its b
    within the grid's limits and boundary speeds, the accelerations of that b by eq. (18),
    its beta, nose force, temperature rows and reversal rows; the power tangents (12) at b
    from the first solve on."""
    sideslip = params.planner.cornering_model == "sideslip"
    m = grid.n_points - 1
    if seed is None:
        b = stop_speeds(grid, initial_speeds(grid, params) if params.sequential
                        else grid.speed_limit**2)
        point = Point(b=b, a=np.zeros(m), beta=np.zeros(grid.n_points),
                      slip=model.Sideslip.zero(m))
        learnt = Learnt()
    else:
        b = _seed_speeds(grid, params, seed.b)
        point = Point(b=b, a=np.diff(b) / (2 * grid.ds), beta=np.zeros(grid.n_points),  # (18)
                      slip=model.Sideslip.zero(m), tangent=_tangent_point(grid, params, b),
                      nose_force=seed.nose_force)
        learnt = Learnt(thermal=_near_thermal_limit(seed.hottest, params),
                        reversal=(set(seed.reversal[0]), set(seed.reversal[1])))
    if sideslip and seed is not None:
        point.beta, point.slip = seed.beta, interval_sideslip(grid.s, seed.beta)
    elif sideslip:  # the first design, at the nodes (trust region) and on the intervals
        nodes, point.slip = sideslip_from_speeds(grid, point.b, params)
        point.beta = nodes.beta
    return point, learnt


def limit_rows(grid: Grid, params: Params, b_hat: np.ndarray, force_hat: np.ndarray,
               slip: model.Sideslip, thermal: bool = True) -> LimitRows:
    """The flyability limits linearised at node speeds b_hat, interval nose forces force_hat
    and interval sideslip slip (the previous iterate); the temperature rows only if thermal."""
    ac, pl = params.aircraft, params.planner
    dt0, g_lo, g_hi = model.interval_time_tangent(grid.s, b_hat, rest_nodes(grid, pl))
    tangent = TimeTangent(dt=dt0, slope_start=g_lo, slope_end=g_hi, b=b_hat)
    thermal_rows = None
    if thermal and pl.thermal_limit == "temperature":
        decay, gain = model.cooling_factors(dt0, params.motor)
        thermal_rows = CoolingRows(decay=decay, gain=gain)
    steering = None
    if ac.steering_angle_max is not None or ac.steering_rate_max is not None:
        kappa = model.interval_curvature(grid.s, grid.curvature)[0]
        delta0, d_force, d_beta, d_dbeta = model.steering_slopes(force_hat, kappa, slip, ac)
        steering = SteeringRows(angle=delta0, d_force=d_force, d_beta=d_beta, d_dbeta=d_dbeta,
                                force=force_hat, beta=slip.beta, dbeta=slip.dbeta)
    return LimitRows(thermal=thermal_rows, dt_tangent=tangent, steering=steering)


def _reversal_arrays(rows: ReversalRows) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """The reversal rows as (steps, directions) arrays per signal, in step order."""
    return tuple((np.array([k for k, _ in sorted(r)], dtype=int),
                  np.array([d for _, d in sorted(r)])) for r in rows)


def _solve_at(grid: Grid, params: Params, point: Point, learnt: Learnt, trust: float,
              start_acceleration: float | None) -> tuple[model.EffortMap, Solution]:
    """One convex solve of eq. (33) linearised at point, with the learnt rows; beta within
    trust (rad) of point.beta with the sideslip model."""
    pl = params.planner
    sideslip = pl.cornering_model == "sideslip"
    kappa, kappa_rate = model.interval_curvature(grid.s, grid.curvature)
    b_mid = midpoints(point.b)
    effort = model.effort_map(kappa, kappa_rate, point.slip, params.aircraft,
                              free_beta=sideslip, a_hat=point.a, b_hat=b_mid)
    if point.nose_force is None:
        point.nose_force = effort.efforts(point.a, b_mid, point.slip)[:, 2]
    limits = limit_rows(grid, params, point.b if point.tangent is None else point.tangent,
                        point.nose_force, point.slip, thermal=learnt.thermal)
    limits = dataclasses.replace(limits, start_acceleration=start_acceleration,
                                 reversal=_reversal_arrays(learnt.reversal))
    sol = solve(Request(grid=grid, effort=effort, params=params, epsilon=pl.epsilon,
                        heat_limit=pl.heat_limit,
                        tangent_at=point.tangent if pl.power_model == "exact" else None,
                        elastic=ELASTIC_WEIGHT if sideslip else None,
                        beta_hat=point.beta if sideslip else None, beta_trust=trust,
                        limits=limits))
    return effort, sol


def _settles(grid: Grid, params: Params, sol: Solution, slip: model.Sideslip,
             learnt: Learnt) -> bool:
    """The loop's test of an answer, apart from the objective's change: zero slack,
    eqs. (23)-(25) with the exact model (sideslip), every exact limit, no reversal. Learns
    from it: the temperature rows if it came close to the limit, its reversal rows."""
    no_slack = (sol.slack is None or sol.slack.max() <= SLACK_TOL) and (
        limit_slack(sol) <= SLACK_TOL)
    consistent = (params.planner.cornering_model != "sideslip"
                  or dynamics_error(grid, sol, slip, params) <= RESIDUAL_TOL["sideslip"])
    exact_q = exact_limits(grid, params, sol, slip)
    within = not limit_problems(exact_q, params)
    learnt.thermal = learnt.thermal or _near_thermal_limit(
        float(exact_q["temperature"].max()), params)
    zigzag = _add_reversal_rows(learnt.reversal, sol, params)
    return no_slack and consistent and within and not zigzag


def _stalled(iteration: int, change: float, sol: Solution) -> bool:
    """Converged onto a limit it cannot meet (diagnosed by the caller): from STALL_AFTER on,
    an unchanged objective that still needs limit slack, with none on the bounds."""
    return (iteration >= STALL_AFTER and change <= SEQ_TOL and limit_slack(sol) > SLACK_TOL
            and (sol.slack is None or sol.slack.max() <= SLACK_TOL))


@dataclass
class _Relaxation:
    """Aitken's relaxation factor of the linearisation point and the step it was judged on."""

    factor: float = 1.0
    last_step: np.ndarray | None = None


def _next_point(grid: Grid, params: Params, point: Point, sol: Solution,
                slip: model.Sideslip, relax: _Relaxation, iteration: int) -> Point:
    """The next linearisation point: the tangents at the answer's b and its nose force;
    b, a and beta under-relaxed from RELAX_AFTER on, which damps two-cycles and keeps the
    fixed points (where answer and point agree); the factor by Aitken's rule on the
    sideslip's steps (on b and a without the sideslip model)."""
    step = _lin_step(sol, point.b, point.a, point.beta if sol.beta is not None else None, grid)
    w = 1.0 if iteration < RELAX_AFTER else _aitken(relax.factor, step, relax.last_step)
    relax.factor, relax.last_step = w, step
    new = Point(b=w * sol.b + (1 - w) * point.b, a=w * sol.a + (1 - w) * point.a,
                beta=point.beta, slip=point.slip, tangent=_tangent_point(grid, params, sol.b),
                nose_force=sol.nose_force)
    if sol.beta is not None:  # the sideslip model's free beta
        new.beta = w * sol.beta + (1 - w) * point.beta
        new.slip = slip if w == 1.0 else interval_sideslip(grid.s, new.beta)
    return new


def solve_sequential(grid: Grid, params: Params, start_acceleration: float | None = None,
                     seed: Seed | None = None) -> LoopResult:
    """Solve with the configured power, cornering and flyability models (the module's
    docstring): from the cold first guess, or from seed (plan.warm.Seed, a previous plan's;
    first_point). A failed solve ends the loop with that answer, unsettled; with the
    sideslip model a solver_error first retries from the same point with half the trust
    region, which a solved step lets regrow."""
    sequential, sideslip = params.sequential, params.planner.cornering_model == "sideslip"
    point, learnt = first_point(grid, params, seed if sequential else None)
    slip, sol, relax, trust = point.slip, None, _Relaxation(), BETA_TRUST
    spent = np.zeros(2)  # s: solve and build times of every solve
    report = LoopReport(iterations=1, objective_change=0.0, sideslip_change_rad=0.0,
                        settled=False, reversal_rows=learnt.reversal)
    for iteration in range(1, SEQ_MAX_ITER + 1):
        effort, new = _solve_at(grid, params, point, learnt, trust, start_acceleration)
        spent += (new.solve_time, new.setup_time)
        if sideslip and new.status == "solver_error" and iteration < SEQ_MAX_ITER:
            trust *= 0.5
            continue
        if new.status not in SOLVED:
            return LoopResult(_timed(new, spent), slip, effort,
                              dataclasses.replace(report, iterations=iteration))
        trust = min(BETA_TRUST, 2 * trust)
        change = np.inf if sol is None else abs(sol.objective - new.objective) / abs(
            new.objective)
        d_beta = 0.0
        if new.beta is not None:  # the sideslip model's free beta
            d_beta = float(np.max(np.abs(new.beta - point.beta)))
            slip = interval_sideslip(grid.s, new.beta)
        sol = new
        report = LoopReport(iterations=iteration, objective_change=float(change),
                            sideslip_change_rad=d_beta, settled=not sequential,
                            reversal_rows=learnt.reversal)
        if not sequential:
            break
        if _settles(grid, params, sol, slip, learnt) and change <= SEQ_TOL:
            report = dataclasses.replace(report, settled=True)
            break
        if _stalled(iteration, change, sol):
            break
        point = _next_point(grid, params, point, sol, slip, relax, iteration)
    assert sol is not None  # the last iteration either solved or returned
    return LoopResult(_timed(sol, spent), slip, effort, report)


def _timed(sol: Solution, spent: np.ndarray) -> Solution:
    """sol with the solve and build times (s) of all the loop's solves."""
    return dataclasses.replace(sol, solve_time=float(spent[0]), setup_time=float(spent[1]))


def _lin_step(sol: Solution, b_lin: np.ndarray, a_hat: np.ndarray,
              beta_lin: np.ndarray | None, grid: Grid) -> np.ndarray:
    """The step from the linearisation point to the solution that the relaxation factor is
    judged on: the sideslip's (by BETA_TRUST), which the consistency residual of eqs.
    (23)-(25) follows; without the sideslip model b's (by the largest speed limit squared)
    and a's (m/s^2). (The speeds' steps also carry the fuel-optimal plan's near-ties of
    bang-bang accelerations, which say nothing of the fixed point's contraction.)"""
    if beta_lin is not None and sol.beta is not None:
        return (sol.beta - beta_lin) / BETA_TRUST
    return np.concatenate([(sol.b - b_lin) / float(np.max(grid.speed_limit)) ** 2, sol.a - a_hat])


def _aitken(w: float, step: np.ndarray, last: np.ndarray | None) -> float:
    """The next relaxation factor by Aitken's rule, w_k = -w_k-1 r_k-1 . (r_k - r_k-1) /
    |r_k - r_k-1|^2 on the steps r (the dynamic relaxation of partitioned fixed-point
    iterations): about 1 where the map converges by itself and about 1/2 on a two-cycle.
    Kept within [RELAXATION, 1]."""
    if last is None:
        return RELAXATION
    change = step - last
    denom = float(change @ change)
    if denom <= 0.0:
        return RELAXATION
    return float(np.clip(-w * float(last @ change) / denom, RELAXATION, 1.0))


def _add_reversal_rows(rows: ReversalRows, sol: Solution, params: Params) -> bool:
    """Adds this iterate's reversal rows (flyability.reversal_rows) of F_yf and T_r - T_l to
    rows, kept from earlier iterates: rows only accumulate (a step with rows in both
    directions is held within 10 % of the bound), so the loop cannot cycle between them;
    True if the iterate had any reversal."""
    found = False
    for kept, x, bound in ((rows[0], sol.nose_force, params.aircraft.nose_force_max),
                           (rows[1], sol.torque_r - sol.torque_l, params.motor.torque_max)):
        new = reversal_rows(x, bound)
        found = found or bool(new)
        kept.update(new)
    return found


def limit_slack(sol: Solution) -> float:
    """The largest slack of any linearised limit (LimitRows) in a solution; 0 without any."""
    return max((float(v.max(initial=0.0)) for v in (sol.limit_slack or {}).values()),
               default=0.0)
