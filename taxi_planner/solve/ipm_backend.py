"""Eq. (33) solved by the structure-exploiting interior-point method (ipm.py) on the conic
data of conic.build: the same arguments, Solution and units as cvxpy_backend.solve."""

from __future__ import annotations

import time

import numpy as np

from ..model.vehicle import EffortMap
from ..params import Params
from ..route.geometry import Grid
from .conic import build, failed, valid_effort_map
from .cvxpy_backend import BETA_TRUST, SOLVER_OPTS, LimitRows, Solution
from .ipm import solve_conic

# ipm's statuses by the names cvxpy gives them (as clarabel_backend.STATUS)
STATUS = {"max_iterations": "user_limit", "numerical_error": "solver_error"}


def solve(grid: Grid, effort: EffortMap, params: Params, epsilon: float,
          heat_limit: float | None, tangent_at: np.ndarray | None = None,
          elastic: float | None = None, beta_hat: np.ndarray | None = None,
          beta_trust: float = BETA_TRUST, limits: LimitRows | None = None) -> Solution:
    """Eq. (33) as cvxpy_backend.solve, by ipm.solve_conic at SOLVER_OPTS' tolerances.
    setup_time is the build and the solver's analysis, solve_time its iterations."""
    t0 = time.perf_counter()
    if not valid_effort_map(effort):
        return failed("invalid_data", grid.n_points, 0.0, time.perf_counter() - t0)
    problem, readout = build(grid, effort, params, epsilon, heat_limit, tangent_at, elastic,
                             beta_hat, beta_trust, limits)
    setup = time.perf_counter() - t0
    result = solve_conic(problem.q, problem.A, problem.b, problem.n_nonneg, problem.soc_dims,
                         **SOLVER_OPTS)
    status = STATUS.get(result.status, result.status)
    setup += result.setup_time
    if status not in ("optimal", "optimal_inaccurate"):
        return failed(status, grid.n_points, result.solve_time, setup)
    return readout.solution(problem, result.x, status, result.solve_time, setup)
