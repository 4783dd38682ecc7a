"""Route in, verified plan out: solve eq. (33), check it independently, post-process.

A plan is returned only if the solver said optimal, the time, fuel and heat recomputed from
the returned arrays agree with the solver's, eqs. (23)-(25) hold and every bound holds.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from .errors import InfeasibleError, InputError, VerificationError
from .model import vehicle as model
from .model.flyability import reversal_rows, reversals, step_rates
from .model.sideslip import (
    START_ACCELERATION,
    initial_speeds,
    interval_sideslip,
    sideslip_from_speeds,
)
from .params import Params
from .route.geometry import Grid
from .route.load import RouteInput
from .route.operators import midpoints
from .route.prepare import prepare_route
from .route.schedule import StartState, rest_nodes
from .solve.backends import solve
from .solve.diagnose import (
    diagnose_deadline,
    diagnose_infeasible,
    diagnose_limits,
    diagnose_slack,
    diagnose_solver_error,
)
from .solve.problem import BETA_TRUST, LimitRows
from .warm import ReversalRows, ReversalRowsS, Seed, other_route, rows_at_s, seed_from_plan

REL_TOL = 1e-4  # recomputed time / fuel / heat vs the solver's epigraph values
BOUND_TOL = 1e-5  # relative slack allowed on bounds
SEQ_TOL = 1e-4  # relative objective change that ends the sequential iteration
RESIDUAL_TOL = {"paper": 1e-6, "sideslip": 1e-4}  # of m g: eqs. (23)-(25), exact model
SEQ_MAX_ITER = 40
RELAX_AFTER = 4  # from this iteration on, the linearisation point is under-relaxed
RELAXATION = 0.5  # the smallest relaxation factor (plan._aitken)
THERMAL_MARGIN = 0.1  # of the rise over ambient: the temperature rows enter this close
STALL_AFTER = 8  # a converged iterate that still needs limit slack from here on is infeasible
ELASTIC_WEIGHT = 100.0  # per unit of bound violation, in the scaled objective (about 1)
SLACK_TOL = 1e-6  # a sideslip plan is accepted only with slack below this
LIMIT_TOL = 1e-3  # relative: temperature (of its rise), steering and jerk limits, exactly
# kg: drive fuel recomputed vs the solver's, absolutely, for a plan that hardly drives (a
# replan that coasts to the end: 1e-8 kg against 2e-8 kg from the epigraph's tolerance)
DRIVE_FUEL_ATOL = 1e-6
# solved: optimal, or Clarabel's AlmostSolved at its reduced tolerances (a 5e-5 gap, within
# SEQ_TOL; solve.problem.SOLVER_OPTS); either way the answer is verified independently (verify)
SOLVED = ("optimal", "optimal_inaccurate")


@dataclass
class Plan:
    """A verified plan; SI units. Every array has one entry per grid point.

    The discretisation is staggered: t, v, the sideslip and the motor temperatures are node
    values; the acceleration and the efforts (torques, nose-gear force, steering angle, main
    gear forces, powers, fuel flow) are held over each interval, entry i from node i to node
    i+1 (the last entry repeats the last interval's). A held torque is what a controller gets
    as a setpoint (resample). steering_rate and the jerk are the steps between neighbouring
    intervals over the time between their midpoints, at the interior nodes (0 at the ends).
    With hold-short stops (grid.dwell) t is the arrival time at each node: the aircraft
    stands at node k from t[k] for grid.dwell[k] (v = 0 there), then drives the interval.
    """

    grid: Grid
    params: Params
    epsilon: float
    heat_limit: float | None
    cornering_model: str
    t: np.ndarray  # s, arrival time
    v: np.ndarray  # m/s
    a: np.ndarray  # m/s^2, held per interval
    torque_left: np.ndarray  # N m
    torque_right: np.ndarray  # N m
    nose_gear_force: np.ndarray  # N, F_yf
    main_gear_force_left: np.ndarray  # N
    main_gear_force_right: np.ndarray  # N
    steering_angle: np.ndarray  # rad
    steering_rate: np.ndarray  # rad/s
    power_left: np.ndarray  # W
    power_right: np.ndarray  # W
    fuel_flow: np.ndarray  # kg/s
    temperature_left: np.ndarray  # degC
    temperature_right: np.ndarray  # degC
    sideslip: np.ndarray  # rad, beta per grid node
    slip: model.Sideslip  # beta, beta', beta'' per interval that the efforts were solved for
    summary: dict = field(default_factory=dict)
    start: StartState | None = None  # where the plan starts, if not from s = 0 at start_speed
    # the sequential loop's rows against reversals, (node s in m, direction) per signal
    # (F_yf, T_r - T_l), for a warm start from this plan (warm.seed_from_plan)
    reversal_rows: ReversalRowsS = field(default_factory=lambda: (set(), set()))

    def held(self, key: str) -> np.ndarray:
        """An interval quantity (a, torque_left, ...) with one entry per interval."""
        return getattr(self, key)[:-1]

    def solution_dict(self) -> dict[str, list[float]]:
        keys = ["t", "v", "a", "torque_left", "torque_right", "nose_gear_force",
                "steering_angle", "main_gear_force_left", "main_gear_force_right"]
        if self.cornering_model != "paper":
            keys.append("sideslip")
        return {k: getattr(self, k).tolist() for k in keys}

    def departures(self) -> np.ndarray:
        """s: the time the aircraft leaves each node, t plus the dwell there."""
        return self.t if self.grid.dwell is None else self.t + self.grid.dwell

    def to_dict(self) -> dict:
        """The plan JSON of the CLI contract."""
        g = self.grid
        objective = {"epsilon": self.epsilon, "heat_limit": self.heat_limit}
        if g.deadline is not None:
            objective["deadlines"] = [{"s_m": float(g.s[k]), "arrive_by_s": float(g.deadline[k])}
                                      for k in g.deadline_nodes]
        return {"status": "optimal", "cornering_model": self.cornering_model,
                "objective": objective,
                "summary": self.summary, "parameters": self.params.to_dict(),
                "grid": self.grid.to_dict(), "solution": self.solution_dict()}


def plan_on_grid(grid: Grid, params: Params, started: float | None = None,
                 start_acceleration: float | None = None, warm: Plan | None = None) -> Plan:
    """Solve, verify and post-process on a prepared grid; start_acceleration (m/s^2): the
    start state's, held within the jerk limit on the first interval (LimitRows).

    warm: a previous plan of the same route (any params) to seed the sequential loop with
    (warm.seed_from_plan). Its answer is accepted only if the loop settled with zero slack
    and the plan passes verify; otherwise the loop runs again from the cold first guess,
    whose answer is judged (and diagnosed) as without a seed. summary["warm_start"] says
    which plan this is, summary["warm_start_fallback"] why a seed was not used.
    """
    started = time.perf_counter() if started is None else started
    plan, spent = None, (0.0, 0.0)
    fallback = None if warm is None else other_route(warm.grid, grid)
    if warm is not None and fallback is None and not params.sequential:
        fallback = "one convex solve: nothing to warm-start"
    if warm is not None and fallback is None:
        plan, sol, info, fallback = _warm_plan(grid, params, start_acceleration, warm)
        if plan is None:  # the warm attempt's solves count too
            spent = (sol.solve_time, sol.setup_time)
    if plan is None:
        sol, slip, effort, info = solve_sequential(grid, params, start_acceleration)
        plan = _accept(grid, params, start_acceleration, sol, slip, effort)
    plan.reversal_rows = rows_at_s(info.pop("reversal_rows"), grid.s)
    info.pop("settled")
    plan.summary.update(info)
    plan.summary["warm_start"] = fallback is None and warm is not None
    if fallback is not None:
        plan.summary["warm_start_fallback"] = fallback
    plan.summary["solver_status"] = sol.status  # of the last solve: optimal or optimal_inaccurate
    plan.summary["solver"] = sol.backend  # the back end of the last solve (auto: which one)
    plan.summary["solve_time_s"] = sol.solve_time + spent[0]  # the convex solver's, all solves
    plan.summary["build_time_s"] = sol.setup_time + spent[1]  # building the conic problems
    plan.summary["wall_time_s"] = time.perf_counter() - started
    return plan


def _accept(grid: Grid, params: Params, start_acceleration: float | None, sol,
            slip: model.Sideslip, effort) -> Plan:
    """The verified plan of the sequential loop's answer, or the error that says why there
    is none (with a diagnosis where the problem is infeasible)."""
    late = sol.status in SOLVED and grid.deadline is not None and float(
        sol.limit_slack["deadline"].max(initial=0.0)) > SLACK_TOL
    if grid.deadline is not None and (late or sol.status in ("infeasible",
                                                             "infeasible_inaccurate")):
        raise InfeasibleError(_deadline_diagnosis(grid, params, start_acceleration))
    if sol.status in ("infeasible", "infeasible_inaccurate"):
        raise InfeasibleError(diagnose_infeasible(grid, effort, params, sol.status))
    solved = sol.status in SOLVED
    if solved and sol.slack is not None and sol.slack.max() > SLACK_TOL:
        raise InfeasibleError(diagnose_slack(grid, effort, params, sol))
    if solved and _limit_slack(sol) > SLACK_TOL:
        raise InfeasibleError(diagnose_limits(grid, params, sol, slip))
    if sol.status == "solver_error":  # numerical trouble: an infeasible problem is diagnosed
        reason = diagnose_solver_error(grid, effort, params)
        if reason is not None:
            raise InfeasibleError(reason)
    if not solved:
        raise VerificationError(f"solver stopped with status {sol.status}; no plan published")
    plan = _post_process(grid, params, slip, sol)
    verify(plan, sol, start_acceleration)
    return plan


def _warm_plan(grid: Grid, params: Params, start_acceleration: float | None, warm: Plan):
    """The sequential loop seeded with the plan `warm`: (plan, solution, info, None) if it
    settled (zero slack, eqs. (23)-(25) and every limit exact) and passed verify, else
    (None, solution, info, why). No diagnosis here: a cold start follows and gives it."""
    sol, slip, _, info = solve_sequential(grid, params, start_acceleration,
                                          seed_from_plan(warm, grid))
    n = info["iterations"]
    if sol.status not in SOLVED:
        return None, sol, info, f"solver status {sol.status} after {n} warm solves"
    if not info["settled"]:
        return None, sol, info, f"the warm-started loop did not settle in {n} solves"
    plan = _post_process(grid, params, slip, sol)
    try:
        verify(plan, sol, start_acceleration)
    except VerificationError as err:
        return None, sol, info, f"{err} (after {n} warm solves)"
    return plan, sol, info, None


def _deadline_diagnosis(grid: Grid, params: Params, start_acceleration: float | None) -> str:
    """Why the deadlines cannot be met: the earliest arrivals, from the time-optimal plan of
    the same grid without deadlines (which raises its own diagnosis if it cannot plan)."""
    fastest = plan_on_grid(dataclasses.replace(grid, deadline=None),
                           params.replace("planner", epsilon=1.0), None, start_acceleration)
    return diagnose_deadline(grid, fastest.t)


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


def solve_sequential(grid: Grid, params: Params, start_acceleration: float | None = None,
                     seed: Seed | None = None):
    """Solve with the configured power, cornering and flyability models.

    Returns (solution, sideslip, effort map, info). One solve for the paper's model with the
    power line (28) and no flyability limits. Otherwise sequential convex programming, each
    solve convex and globally optimal for its data:
    - power `exact`: each solve replaces eq. (12) by its tangents at the previous speeds
      (convex-concave procedure: every solve respects (12));
    - cornering `sideslip`: beta is a variable; the main-gear force is linearised in
      (beta, beta') around the previous solve's beta (the first from a steady-turn design,
      sideslip.sideslip_from_speeds), within a trust region, and the small product terms use
      the previous beta. These solves are elastic (bounds may be exceeded at an exact L1
      penalty), and a plan is accepted only with zero slack;
    - the temperature limit (13) with cooling factors from the previous interval times, the
      steering angle (4) linearised at the previous nose force and sideslip (the temperature
      rows from the first iterate within THERMAL_MARGIN of the limit on), and the rate
      limits (steering rate, jerk) against the tangent of the interval times at the previous
      speeds (LimitRows; all elastic, accepted only with zero slack);
    - zero effort reversals (flyability.reversals of F_yf and T_r - T_l): a reversal is not
      a convex condition, so each iterate's reversals give rows that rule them out
      (flyability.reversal_rows), kept for every later solve, and an iterate with a reversal
      is not accepted.
    It stops when the objective changes by less than SEQ_TOL (relative), the slack is zero,
    there is no reversal,
    (sideslip) eqs. (23)-(25) hold with the exact model to RESIDUAL_TOL and every limit holds
    when recomputed exactly (exact_limits); info reports the iterations and the last changes
    of the objective and of beta, whether it settled (info["settled"]: stopped by the
    test above) and its reversal rows (info["reversal_rows"], warm.ReversalRows).

    seed (warm.Seed, a previous plan's): the first linearisation point instead of the cold
    first guess: its b within the grid's limits and boundary speeds (_seed_speeds), the
    accelerations of that b by eq. (18), its beta, nose force, temperature rows and reversal
    rows; the power tangents (12) at b from the first solve on.
    """
    pl = params.planner
    sideslip = pl.cornering_model == "sideslip"
    exact = pl.power_model == "exact"
    elastic = ELASTIC_WEIGHT if sideslip else None
    m = grid.n_points - 1
    kappa, kappa_rate = model.interval_curvature(grid.s, grid.curvature)
    sequential = params.sequential
    seed = seed if sequential else None
    # the first linearisation point; the paper's one-shot model linearises nothing
    b_hat, sol, solve_time, build_time = None, None, 0.0, 0.0
    a_hat = np.zeros(m)
    force_hat = None
    # the temperature rows enter once an iterate comes within THERMAL_MARGIN of the limit and
    # stay: an inactive constraint does not change a convex optimum, and it costs solve time
    thermal_on = False
    reversal: ReversalRows = (set(), set())  # rows against reversals of F_yf, T_r - T_l
    if seed is None:
        b_lin = stop_speeds(grid, initial_speeds(grid, params) if sequential
                            else grid.speed_limit**2)
    else:
        b_lin = _seed_speeds(grid, params, seed.b)
        a_hat = np.diff(b_lin) / (2 * grid.ds)  # eq. (18)
        b_hat = np.maximum(b_lin, 1e-6)
        b_hat[rest_nodes(grid, pl)] = 0.0
        force_hat = seed.nose_force
        thermal_on = _near_thermal_limit(seed.hottest, params)
        reversal = (set(seed.reversal[0]), set(seed.reversal[1]))
    if sideslip and seed is not None:
        beta_lin = seed.beta
        lin = interval_sideslip(grid.s, beta_lin)
    elif sideslip:  # the first design, at the nodes (trust region) and on the intervals
        nodes, lin = sideslip_from_speeds(grid, b_lin, params)
        beta_lin = nodes.beta
    else:
        beta_lin, lin = np.zeros(grid.n_points), model.Sideslip.zero(m)
    slip = lin  # the sideslip the effort map is linearised at (lin) and of the solution
    trust = BETA_TRUST
    settled = False
    w, last_step = 1.0, None
    info = {"iterations": 1, "objective_change": 0.0, "sideslip_change_rad": 0.0}
    for iteration in range(1, SEQ_MAX_ITER + 1):
        b_mid = midpoints(b_lin)
        effort = model.effort_map(kappa, kappa_rate, lin, params.aircraft, free_beta=sideslip,
                                  a_hat=a_hat, b_hat=b_mid)
        if force_hat is None:
            force_hat = effort.efforts(a_hat, b_mid, lin)[:, 2]
        limits = limit_rows(grid, params, b_lin if b_hat is None else b_hat, force_hat, lin,
                            thermal=thermal_on)
        limits = dataclasses.replace(limits, start_acceleration=start_acceleration,
                                     reversal=tuple(
            (np.array([k for k, _ in sorted(r)], dtype=int), np.array([d for _, d in sorted(r)]))
            for r in reversal))
        new = solve(grid, effort, params, pl.epsilon, pl.heat_limit,
                    tangent_at=b_hat if exact else None, elastic=elastic,
                    beta_hat=beta_lin if sideslip else None, beta_trust=trust, limits=limits)
        solve_time, build_time = solve_time + new.solve_time, build_time + new.setup_time
        if sideslip and new.status == "solver_error" and iteration < SEQ_MAX_ITER:
            trust *= 0.5  # a failed step: retry from the same point with a smaller step
            continue
        if new.status not in SOLVED:
            return new, slip, effort, {**info, "iterations": iteration, "settled": False,
                                       "reversal_rows": reversal}
        trust = min(BETA_TRUST, 2 * trust)  # a solved step lets a halved trust region regrow
        change = np.inf if sol is None else abs(sol.objective - new.objective) / abs(
            new.objective)
        d_beta = 0.0
        if sideslip:
            d_beta = float(np.max(np.abs(new.beta - beta_lin)))
            slip = interval_sideslip(grid.s, new.beta)
        sol = new
        info = {"iterations": iteration, "objective_change": float(change),
                "sideslip_change_rad": d_beta}
        if not sequential:
            break
        no_slack = (sol.slack is None or sol.slack.max() <= SLACK_TOL) and (
            _limit_slack(sol) <= SLACK_TOL)
        consistent = (not sideslip or dynamics_error(grid, sol, slip, params)
                      <= RESIDUAL_TOL["sideslip"])
        exact_q = exact_limits(grid, params, sol, slip)
        within = not limit_problems(exact_q, params)
        thermal_on = thermal_on or _near_thermal_limit(float(exact_q["temperature"].max()),
                                                       params)
        zigzag = _add_reversal_rows(reversal, sol, params)
        settled = no_slack and consistent and within and not zigzag and change <= SEQ_TOL
        if settled:
            break
        if (iteration >= STALL_AFTER and change <= SEQ_TOL and _limit_slack(sol) > SLACK_TOL
                and (sol.slack is None or sol.slack.max() <= SLACK_TOL)):
            break  # converged onto a limit it cannot meet: diagnosed in plan_on_grid
        b_hat = np.maximum(sol.b, 1e-6)
        b_hat[rest_nodes(grid, params.planner)] = 0.0
        force_hat = sol.nose_force
        # next linearisation point: under-relaxed from RELAX_AFTER on, which damps two-cycles
        # and keeps the fixed points (where solution and point agree); the factor by
        # Aitken's rule on the sideslip's steps (on b and a without the sideslip model)
        step = _lin_step(sol, b_lin, a_hat, beta_lin if sideslip else None, grid)
        w = 1.0 if iteration < RELAX_AFTER else _aitken(w, step, last_step)
        last_step = step
        a_hat, b_lin = w * sol.a + (1 - w) * a_hat, w * sol.b + (1 - w) * b_lin
        if sideslip:
            beta_lin = w * sol.beta + (1 - w) * beta_lin
            lin = slip if w == 1.0 else interval_sideslip(grid.s, beta_lin)
    return (dataclasses.replace(sol, solve_time=solve_time, setup_time=build_time), slip, effort,
            {**info, "settled": settled or not sequential, "reversal_rows": reversal})


def _lin_step(sol, b_lin, a_hat, beta_lin, grid: Grid) -> np.ndarray:
    """The step from the linearisation point to the solution that the relaxation factor is
    judged on: the sideslip's (by BETA_TRUST), which the consistency residual of eqs.
    (23)-(25) follows; without the sideslip model b's (by the largest speed limit squared)
    and a's (m/s^2). (The speeds' steps also carry the fuel-optimal plan's near-ties of
    bang-bang accelerations, which say nothing of the fixed point's contraction.)"""
    if beta_lin is not None:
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


def _add_reversal_rows(rows: tuple[set, set], sol, params: Params) -> bool:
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


def _limit_slack(sol) -> float:
    return max((float(v.max(initial=0.0)) for v in (sol.limit_slack or {}).values()),
               default=0.0)


def limit_rows(grid: Grid, params: Params, b_hat: np.ndarray, force_hat: np.ndarray,
               slip: model.Sideslip, thermal: bool = True) -> LimitRows:
    """The flyability limits linearised at node speeds b_hat, interval nose forces force_hat
    and interval sideslip slip (the previous iterate); the temperature rows only if thermal."""
    ac, pl = params.aircraft, params.planner
    tangent = model.interval_time_tangent(grid.s, b_hat, rest_nodes(grid, params.planner)) + (
        b_hat,)
    thermal_rows = (model.cooling_factors(tangent[0], params.motor)
                    if thermal and pl.thermal_limit == "temperature" else None)
    steering = None
    if ac.steering_angle_max is not None or ac.steering_rate_max is not None:
        kappa = model.interval_curvature(grid.s, grid.curvature)[0]
        steering = model.steering_slopes(force_hat, kappa, slip, ac) + (
            force_hat, slip.beta, slip.dbeta)
    return LimitRows(thermal=thermal_rows, dt_tangent=tangent, steering=steering)


def exact_limits(grid: Grid, params: Params, sol, slip: model.Sideslip) -> dict:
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


def dynamics_error(grid: Grid, sol, slip: model.Sideslip, params: Params) -> float:
    """Largest residual of eqs. (23)-(25) with the exact model (interval_residuals)."""
    return float(np.max(np.abs(interval_residuals(
        grid, sol.a, sol.b, sol.torque_l, sol.torque_r, sol.nose_force, slip, params))))


def _held(x: np.ndarray) -> np.ndarray:
    """Interval values as one entry per grid point (the last repeats the last interval's)."""
    return np.append(x, x[-1])


def _node_rates(x: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """step_rates at the interior nodes, 0 at the first and last node."""
    return np.concatenate([[0.0], step_rates(x, dt), [0.0]])


def _post_process(grid: Grid, params: Params, slip: model.Sideslip, sol) -> Plan:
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
    summary = {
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


def verify(plan: Plan, sol, start_acceleration: float | None = None) -> None:
    """Independent checks of a solver answer; raises VerificationError on any failure."""
    g, p = plan.grid, plan.params
    ac, mo, s = p.aircraft, p.motor, plan.summary
    problems = []
    due = g.deadline_nodes
    if due.size and np.any(plan.t[due] > g.deadline[due] * (1 + REL_TOL)):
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


def resample(plan: Plan, period: float) -> dict[str, np.ndarray]:
    """The plan at a fixed time step `period` (s), for setpoints.

    Within each interval the acceleration is constant (the same assumption as the time
    formula), so s(t) and v(t) are exact; the torques and the nose-gear force are held over
    their interval, as planned (zero-order hold); the steering angle follows
    blended_steering through the intervals' midpoints, flat before the first and after the
    last; the sideslip and the path are interpolated in s. At a hold-short stop the aircraft
    stands for the dwell (zero speed, acceleration and efforts); the steering angle runs
    between the neighbouring intervals' as blended_steering has it.
    """
    if not period > 0:
        raise ValueError("period must be positive")
    t_out = np.arange(0.0, plan.t[-1], period)
    t_out = np.append(t_out, plan.t[-1]) if plan.t[-1] - t_out[-1] > 1e-9 else t_out
    k = np.clip(np.searchsorted(plan.t, t_out, side="right") - 1, 0, plan.t.size - 2)
    depart = plan.departures()
    tau = t_out - depart[k]
    acc = plan.a[k]
    standing = None
    if plan.grid.dwell is not None:
        standing = tau < 0  # within the dwell at node k
        tau, acc = np.maximum(tau, 0.0), np.where(standing, 0.0, acc)
    v = plan.v[k] + acc * tau
    s = np.minimum(plan.grid.s[k] + plan.v[k] * tau + 0.5 * acc * tau**2, plan.grid.s[-1])
    out = {"t": t_out, "s": s, "v": v, "a": acc}
    for key in ("torque_left", "torque_right", "nose_gear_force"):
        out[key] = getattr(plan, key)[k] if standing is None else np.where(
            standing, 0.0, getattr(plan, key)[k])
    delta = plan.held("steering_angle")
    # the intervals' midpoints in time, each from its node's departure to the next arrival
    knots = np.concatenate([[0.0], 0.5 * (depart[:-1] + plan.t[1:]), [plan.t[-1]]])
    out["steering_angle"], out["steering_rate"] = blended_steering(
        knots, np.concatenate([delta[:1], delta, delta[-1:]]), t_out)
    out["sideslip"] = np.interp(s, plan.grid.s, plan.sideslip)
    out["heading"] = np.interp(s, plan.grid.s, plan.grid.heading)
    out["x"] = np.interp(s, plan.grid.s, plan.grid.x)
    out["y"] = np.interp(s, plan.grid.s, plan.grid.y)
    return out


def setpoint_arrays(plan: Plan, period: float) -> dict[str, np.ndarray]:
    """Positions, velocities and accelerations (n_samples, 4) of the joints, and t.

    Within a sample interval every joint moves at the constant acceleration given at its start
    (the last point's is 0: the plan ends at rest when planner.end_speed is 0). The path and
    wheel joints are exact within each grid interval (constant acceleration, the time formula's
    assumption); the nose-gear angle and rate are those of plan.resample (C1, the rate within
    the planned steps, so within aircraft.steering_rate_max). The joints of the ROS
    setpoints (ros.convert.JOINTS): path s (m), the wheel angles s / R_R (rad), the steering
    angle (rad).
    """
    out = resample(plan, period)
    t, rr = out["t"], plan.params.aircraft.wheel_radius
    v = out["v"].copy()
    if plan.params.planner.end_speed == 0:
        v[-1] = 0.0  # the solver's last b is 0 to its tolerance (v about 1e-6 m/s)
    delta, rate = out["steering_angle"], out["steering_rate"].copy()
    if v[-1] == 0:
        rate[-1] = 0.0
    pos = np.column_stack([out["s"], out["s"] / rr, out["s"] / rr, delta])
    vel = np.column_stack([v, v / rr, v / rr, rate])
    acc = np.zeros_like(vel)
    acc[:-1] = np.diff(vel, axis=0) / np.diff(t)[:, None]
    effort = np.column_stack([np.zeros_like(t), out["torque_left"], out["torque_right"],
                              out["nose_gear_force"]])
    return {"t": t, "positions": pos, "velocities": vel, "accelerations": acc,
            "effort": effort}


def blended_steering(knots: np.ndarray, angle: np.ndarray, t: np.ndarray):
    """Steering angle (rad) and rate (rad/s) at times t (s): the lines between the knots
    (t, angle), each corner rounded by a parabola over +-h around its knot, h half the shorter
    of the two segments there. C1 (a rate without jumps, for a controller), and the rate runs
    linearly from one segment's slope to the next, so it never exceeds the larger of the two:
    the steps that the steering rate limit bounds (plan.verify). The angle stays between the
    two lines, within |change of slope| h / 4 of the knot's value."""
    span = np.diff(knots)
    slope = np.diff(angle) / span
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, span.size - 1)
    value, rate = angle[k] + slope[k] * (t - knots[k]), slope[k].copy()
    half = 0.5 * np.minimum(span[:-1], span[1:])  # per interior knot 1 .. m-1
    for j in (k, k + 1):  # the knots either side; their blends do not overlap
        inner = (j >= 1) & (j <= half.size)
        jj = np.where(inner, j, 1)
        h = half[jj - 1]
        tau = t - (knots[jj] - h)
        on = inner & (tau >= 0) & (tau <= 2 * h)
        s0, s1 = slope[jj - 1], slope[jj]
        blend = angle[jj] - s0 * h + s0 * tau + (s1 - s0) * tau**2 / (4 * h)
        value, rate = (np.where(on, blend, value),
                       np.where(on, s0 + (s1 - s0) * tau / (2 * h), rate))
    return value, rate


def plan_route(route: RouteInput, params: Params, start: StartState | None = None,
               arrive_by: float | None = None, warm: Plan | None = None) -> Plan:
    """Route vertices in, verified plan out (wall time counted from here).

    start: plan the rest of the route from this state (s in m of the route, as in a plan
    from its beginning; its speed replaces planner.start_speed). arrive_by: a deadline at the
    end, in s after the start (the route's own per-vertex deadlines and stops apply too).
    warm: a previous plan of the same route (other params, start or deadlines allowed) to
    warm-start the sequential loop from (plan_on_grid); a replan then takes a few solves.
    """
    started = time.perf_counter()
    if arrive_by is not None and not (np.isfinite(arrive_by) and arrive_by > 0):
        raise InputError(f"{route.where}: arrive_by = {arrive_by} s must be positive (s after "
                         "the start; a deadline <= 0 is in the past)")
    if start is not None and start.speed is not None and np.isfinite(start.speed):
        # planner.start_speed > 0 (its range); a start state may be at rest (v0 = 0)
        params = dataclasses.replace(params, planner=dataclasses.replace(
            params.planner, start_speed=max(float(start.speed), 0.0)))
    prepared = prepare_route(route, params.planner, start, arrive_by)
    prepare_time = time.perf_counter() - started
    plan = plan_on_grid(prepared.grid, params, started=started,
                        start_acceleration=None if start is None else start.acceleration,
                        warm=warm)
    plan.start = start
    if start is not None:
        plan.summary["start"] = {"s_m": float(prepared.grid.s[0]),
                                 "speed_mps": params.planner.start_speed,
                                 "acceleration_mps2": start.acceleration}
    plan.summary["prepare_time_s"] = prepare_time  # route smoothing and the grid
    plan.summary["pushback_left_out_m"] = prepared.pushback_left_out_m
    if prepared.smoothed is not None:
        plan.summary["smoothing_max_deviation_m"] = prepared.smoothed.max_deviation
        plan.summary["min_fillet_radius_m"] = min((c[3] for c in prepared.smoothed.corners),
                                                  default=None)
    return plan
