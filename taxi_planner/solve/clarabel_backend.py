"""Eq. (33) solved by Clarabel directly on the scipy.sparse conic data of conic.build.

The same problem, arguments and Solution as cvxpy_backend.solve, without cvxpy's
canonicalisation: the build takes milliseconds and the problem has no equality rows (conic.py).
Clarabel's statuses are reported by the names cvxpy gives them.
"""

from __future__ import annotations

import time

import clarabel
import numpy as np
import scipy.sparse as sp

from ..model.vehicle import EffortMap
from ..params import Params
from ..route.geometry import Grid
from .conic import ConicProblem, build, failed, valid_effort_map
from .cvxpy_backend import BETA_TRUST, SOLVER_OPTS, LimitRows, Solution

# cvxpy's names for Clarabel's statuses (cvxpy's CLARABEL.STATUS_MAP)
STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "user_limit",
    "MaxTime": "user_limit",
}
# Beyond the tolerances (cvxpy_backend.SOLVER_OPTS, shared by the back ends): iterative
# refinement of the KKT solves costs about half of each iteration here and does not change
# the optimum at the requested 1e-6 gap (measured: README, "Solver back ends").
TUNING = dict(iterative_refinement_enable=False)


def settings(**overrides) -> clarabel.DefaultSettings:
    """Clarabel's settings: SOLVER_OPTS and TUNING, with overrides."""
    out = clarabel.DefaultSettings()
    out.verbose = False
    for key, value in {**SOLVER_OPTS, **TUNING, **overrides}.items():
        setattr(out, key, value)
    return out


def solve_conic(problem: ConicProblem, options: clarabel.DefaultSettings | None = None):
    """Clarabel's answer to the conic problem: (status as cvxpy names it, x, solve time s)."""
    cones = [clarabel.NonnegativeConeT(problem.n_nonneg)] if problem.n_nonneg else []
    cones += [clarabel.SecondOrderConeT(dim) for dim in problem.soc_dims]
    width = problem.q.size
    solver = clarabel.DefaultSolver(sp.csc_matrix((width, width)), problem.q, problem.A,
                                    problem.b, cones, options or settings())
    result = solver.solve()
    return (STATUS.get(str(result.status), "solver_error"), np.asarray(result.x),
            float(result.solve_time))


def solve(grid: Grid, effort: EffortMap, params: Params, epsilon: float,
          heat_limit: float | None, tangent_at: np.ndarray | None = None,
          elastic: float | None = None, beta_hat: np.ndarray | None = None,
          beta_trust: float = BETA_TRUST, limits: LimitRows | None = None) -> Solution:
    """Eq. (33) as cvxpy_backend.solve (the same arguments, Solution and units), by Clarabel
    on conic.build's data. setup_time is the build, solve_time Clarabel's own."""
    t0 = time.perf_counter()
    if not valid_effort_map(effort):
        return failed("invalid_data", grid.n_points, 0.0, time.perf_counter() - t0)
    problem, readout = build(grid, effort, params, epsilon, heat_limit, tangent_at, elastic,
                             beta_hat, beta_trust, limits)
    setup = time.perf_counter() - t0
    status, x, solve_time = solve_conic(problem)
    if status not in ("optimal", "optimal_inaccurate"):
        return failed(status, grid.n_points, solve_time, setup)
    return readout.solution(problem, x, status, solve_time, setup)
