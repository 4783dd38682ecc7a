"""The solver back ends of eq. (33), by the name `planner.solver` gives (params.SOLVERS).

Each takes the arguments of cvxpy_backend.solve and returns its Solution. A new back end is
one entry in BACKENDS (and its name in params.SOLVERS); one that solves conic.ConicProblem
data is `"name": functools.partial(conic.solve_with, its_conic_solver)` (conic.ConicSolver).
"""

from __future__ import annotations

from collections.abc import Callable

from ..model.vehicle import EffortMap
from ..params import Params
from ..route.geometry import Grid
from . import clarabel_backend, ipm_backend
from .problem import Solution


def _cvxpy(*args, **kwargs) -> Solution:
    """cvxpy_backend.solve, imported on first use: cvxpy's import (0.6-0.7 s on a quiet
    machine, scipy.stats with it) is then paid only by those who plan with the reference model."""
    from . import cvxpy_backend

    return cvxpy_backend.solve(*args, **kwargs)


BACKENDS: dict[str, Callable[..., Solution]] = {
    "clarabel": clarabel_backend.solve,  # direct scipy.sparse build, Clarabel
    "cvxpy": _cvxpy,  # the readable reference model
    "ipm": ipm_backend.solve,  # direct build, the banded interior-point method (ipm.py)
}
AUTO = "clarabel"  # the fastest back end that supports every model


def backend(name: str) -> Callable[..., Solution]:
    """The solve function of a back end name (or auto)."""
    return BACKENDS[AUTO if name == "auto" else name]


def solve(grid: Grid, effort: EffortMap, params: Params, *args, **kwargs) -> Solution:
    """cvxpy_backend.solve's problem, by the back end params.planner.solver names."""
    return backend(params.planner.solver)(grid, effort, params, *args, **kwargs)
