"""The solver back ends of eq. (33), by the name `planner.solver` gives (params.SOLVERS).

The readable reference model in cvxpy is a test oracle (test/cvxpy_reference.py), not a
back end.

Each takes a problem.Request and returns its Solution. A new back end is one entry in
BACKENDS (and its name in params.SOLVERS); one that solves conic.ConicProblem data is
`"name": functools.partial(conic.solve_with, its_conic_solver)` (conic.ConicSolver).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from ..errors import InputError
from . import clarabel_backend, reach
from .problem import Request, Solution

BACKENDS: dict[str, Callable[[Request], Solution]] = {
    "clarabel": clarabel_backend.solve,  # direct scipy.sparse build, Clarabel
    "reach": reach.solve,  # the time-optimal case only, exactly, in two passes (reach.py)
}
# auto's conic back end, for every solve reach does not apply to: Clarabel, whose kept solver
# each solve of the same pattern of the sequential loop updates (clarabel_backend._Reuse)
AUTO = "clarabel"


def backend(name: str) -> Callable[[Request], Solution]:
    """The solve function of a back end's name (of BACKENDS; solve resolves auto)."""
    return BACKENDS[name]


def solve(request: Request) -> Solution:
    """The request's solve, by the back end its params.planner.solver names.

    auto: reach where the call is its time-optimal case (reach.py), else AUTO (Clarabel).
    reach named for any other call is an InputError that says why (one line)."""
    name = request.params.planner.solver
    if name in ("auto", "reach"):
        sol = reach.solve(request)
        if sol.status != reach.UNSUPPORTED:
            return dataclasses.replace(sol, backend="reach")
        if name == "reach":
            why = reach.why_unsupported(request)
            raise InputError(f"planner.solver = reach solves the time-optimal paper model "
                             f"only: {why}; use auto or clarabel")
    chosen = AUTO if name == "auto" else name
    sol = backend(chosen)(request)
    return dataclasses.replace(sol, backend=chosen)
