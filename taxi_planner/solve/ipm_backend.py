"""Eq. (33) solved by the structure-exploiting interior-point method (ipm.py) on the conic
data of conic.build: the same arguments, Solution and units as cvxpy_backend.solve."""

from __future__ import annotations

from functools import partial

import numpy as np

from .conic import ConicProblem, solve_with
from .ipm import solve_conic
from .problem import SOLVER_OPTS

# ipm's statuses by the names cvxpy gives them (as clarabel_backend.STATUS)
STATUS = {"max_iterations": "user_limit", "numerical_error": "solver_error"}


def ipm(problem: ConicProblem) -> tuple[str, np.ndarray, float]:
    """ipm.solve_conic at SOLVER_OPTS' tolerances (read at call time): (status as cvxpy names
    it, x, seconds of the solver's pattern analysis and iterations)."""
    result = solve_conic(problem.q, problem.A, problem.b, problem.n_nonneg, problem.soc_dims,
                         **SOLVER_OPTS)
    return (STATUS.get(result.status, result.status), result.x,
            result.setup_time + result.solve_time)


solve = partial(solve_with, ipm)  # conic.solve_with: setup_time is the build
