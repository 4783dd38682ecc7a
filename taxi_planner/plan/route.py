"""Route in, verified plan out: prepare the route, run the sequential loop on its grid,
accept (or diagnose) the answer, verify it independently and post-process it.

A plan is returned only if the solver said optimal, the time, fuel and heat recomputed from
the returned arrays agree with the solver's, eqs. (23)-(25) hold and every bound holds.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..errors import InfeasibleError, InputError, VerificationError
from ..model import vehicle as model
from ..params import Params
from ..route.geometry import Grid
from ..route.load import RouteInput
from ..route.prepare import prepare_route
from ..route.schedule import StartState
from ..solve.diagnose import (
    diagnose_deadline,
    diagnose_infeasible,
    diagnose_limits,
    diagnose_slack,
    diagnose_solver_error,
)
from ..solve.problem import Solution
from .record import Plan
from .sequential import SLACK_TOL, SOLVED, LoopResult, limit_slack, solve_sequential
from .verify import post_process, verify
from .warm import other_route, rows_at_s, seed_from_plan


@dataclass(frozen=True)
class _WarmAttempt:
    """A warm-started loop's outcome: its verified plan, or None and why not (fallback)."""

    result: LoopResult
    plan: Plan | None
    fallback: str | None


def plan_on_grid(grid: Grid, params: Params, started: float | None = None,
                 start_acceleration: float | None = None, warm: Plan | None = None) -> Plan:
    """Solve, verify and post-process on a prepared grid; start_acceleration (m/s^2): the
    start state's, held within the jerk limit on the first interval (LimitRows); started:
    the perf_counter time (s) the wall time is counted from.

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
        attempt = _warm_plan(grid, params, start_acceleration, warm)
        plan, result, fallback = attempt.plan, attempt.result, attempt.fallback
        if plan is None:  # the warm attempt's solves count too
            spent = (result.solution.solve_time, result.solution.setup_time)
    if plan is None:
        result = solve_sequential(grid, params, start_acceleration)
        plan = _accept(grid, params, start_acceleration, result.solution, result.slip,
                       result.effort)
    sol = result.solution
    plan.reversal_rows = rows_at_s(result.report.reversal_rows, grid.s)
    plan.summary.update(result.report.summary())
    plan.summary["warm_start"] = fallback is None and warm is not None
    if fallback is not None:
        plan.summary["warm_start_fallback"] = fallback
    plan.summary["solver_status"] = sol.status  # of the last solve: optimal or optimal_inaccurate
    plan.summary["solver"] = sol.backend  # the back end of the last solve (auto: which one)
    plan.summary["solve_time_s"] = sol.solve_time + spent[0]  # the convex solver's, all solves
    plan.summary["build_time_s"] = sol.setup_time + spent[1]  # building the conic problems
    plan.summary["wall_time_s"] = time.perf_counter() - started
    return plan


def _accept(grid: Grid, params: Params, start_acceleration: float | None, sol: Solution,
            slip: model.Sideslip, effort: model.EffortMap) -> Plan:
    """The verified plan of the sequential loop's answer, or the error that says why there
    is none (with a diagnosis where the problem is infeasible)."""
    late = (sol.status in SOLVED and grid.deadline is not None and sol.limit_slack is not None
            and float(sol.limit_slack["deadline"].max(initial=0.0)) > SLACK_TOL)
    if grid.deadline is not None and (late or sol.status in ("infeasible",
                                                             "infeasible_inaccurate")):
        raise InfeasibleError(_deadline_diagnosis(grid, params, start_acceleration))
    if sol.status in ("infeasible", "infeasible_inaccurate"):
        raise InfeasibleError(diagnose_infeasible(grid, effort, params, sol.status))
    solved = sol.status in SOLVED
    if solved and sol.slack is not None and sol.slack.max() > SLACK_TOL:
        raise InfeasibleError(diagnose_slack(grid, effort, params, sol))
    if solved and limit_slack(sol) > SLACK_TOL:
        raise InfeasibleError(diagnose_limits(grid, params, sol, slip))
    if sol.status == "solver_error":  # numerical trouble: an infeasible problem is diagnosed
        reason = diagnose_solver_error(grid, effort, params)
        if reason is not None:
            raise InfeasibleError(reason)
    if not solved:
        raise VerificationError(f"solver stopped with status {sol.status}; no plan published")
    plan = post_process(grid, params, slip, sol)
    verify(plan, sol, start_acceleration)
    return plan


def _warm_plan(grid: Grid, params: Params, start_acceleration: float | None,
               warm: Plan) -> _WarmAttempt:
    """The sequential loop seeded with the plan `warm`, and its plan if it settled (zero
    slack, eqs. (23)-(25) and every limit exact) and passed verify, else why not. No
    diagnosis here: a cold start follows and gives it."""
    result = solve_sequential(grid, params, start_acceleration, seed_from_plan(warm, grid))
    sol, n = result.solution, result.report.iterations
    if sol.status not in SOLVED:
        return _WarmAttempt(result, None, f"solver status {sol.status} after {n} warm solves")
    if not result.report.settled:
        return _WarmAttempt(result, None, f"the warm-started loop did not settle in {n} solves")
    plan = post_process(grid, params, result.slip, sol)
    try:
        verify(plan, sol, start_acceleration)
    except VerificationError as err:
        return _WarmAttempt(result, None, f"{err} (after {n} warm solves)")
    return _WarmAttempt(result, plan, None)


def _deadline_diagnosis(grid: Grid, params: Params, start_acceleration: float | None) -> str:
    """Why the deadlines cannot be met: the earliest arrivals, from the time-optimal plan of
    the same grid without deadlines (which raises its own diagnosis if it cannot plan)."""
    fastest = plan_on_grid(dataclasses.replace(grid, deadline=None),
                           params.replace("planner", epsilon=1.0), None, start_acceleration)
    return diagnose_deadline(grid, fastest.t)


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
        plan.summary["min_fillet_radius_m"] = min((c.radius for c in prepared.smoothed.corners),
                                                  default=None)
    return plan
