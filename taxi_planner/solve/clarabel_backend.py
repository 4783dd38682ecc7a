"""Eq. (33) solved by Clarabel directly on the scipy.sparse conic data of conic.build.

The conic build takes milliseconds and the problem has no equality rows (conic.py); the
readable reference model in cvxpy (test/cvxpy_reference.py) checks it in the tests.
Clarabel's statuses are reported by the names cvxpy gives them.
"""

from __future__ import annotations

import threading
import weakref
from functools import partial
from typing import Any

import clarabel
import numpy as np
import scipy.sparse as sp

from ..params import Solver
from .conic import ConicProblem, solve_with
from .problem import Request, Solution

# Clarabel's statuses by the names cvxpy gives them (cvxpy's CLARABEL.STATUS_MAP), except
# its stops at a limit of params.Solver, which cvxpy calls user_limit alike
STATUS = {
    "Solved": "optimal",
    "AlmostSolved": "optimal_inaccurate",
    "PrimalInfeasible": "infeasible",
    "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "DualInfeasible": "unbounded",
    "AlmostDualInfeasible": "unbounded_inaccurate",
    "MaxIterations": "iteration_limit",
    "MaxTime": "time_limit",
}


def options(solver: Solver) -> dict[str, float | int]:
    """The solver section's tolerances and limits by Clarabel's setting names."""
    out: dict[str, float | int] = dict(
        tol_gap_abs=solver.gap_tolerance_abs, tol_gap_rel=solver.gap_tolerance_rel,
        tol_feas=solver.feasibility_tolerance,
        reduced_tol_gap_abs=solver.reduced_gap_tolerance_abs,
        reduced_tol_gap_rel=solver.reduced_gap_tolerance_rel,
        reduced_tol_feas=solver.reduced_feasibility_tolerance,
        max_iter=int(solver.max_iterations))
    if solver.time_limit_s is not None:
        out["time_limit"] = solver.time_limit_s
    return out


def settings(solver: Solver) -> clarabel.DefaultSettings:
    """Clarabel's settings: the solver section's (options), quiet, and without iterative
    refinement of the KKT solves, which costs about half of each iteration here and does not
    change the optimum at the requested 1e-6 gap (measured: docs/benchmarks.md)."""
    out = clarabel.DefaultSettings()
    out.verbose = False
    out.iterative_refinement_enable = False
    for key, value in options(solver).items():
        setattr(out, key, value)
    return out


class _Reuse:
    """The last Clarabel solver of one grid's sequential loop, with its problem's pattern.

    The loop (plan.sequential.solve_sequential) poses the same sparsity pattern again and again once
    no new limit rows appear. Clarabel's setup (equilibration, the KKT matrix's ordering and
    symbolic factorisation) is then spent again for nothing; its data update keeps them and
    takes the new values (about a quarter of the setup's time). Only solves of the same grid
    object are reused (a weak reference): another plan, or a repeat of the same plan, starts
    afresh, so a plan does not depend on what was planned before it.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._owner: weakref.ref | None = None
        self._key: tuple | None = None
        self._solver = None

    @staticmethod
    def key(problem: ConicProblem, solver: Solver) -> tuple:
        """The problem's pattern and the settings the kept solver was made with."""
        A = problem.A
        return (A.shape, problem.n_nonneg, tuple(problem.soc_dims), A.indptr.tobytes(),
                A.indices.tobytes(), solver)

    def take(self, owner: object, key: tuple) -> Any:
        """The kept solver if it is owner's and has this pattern, else None."""
        with self._lock:
            if (self._owner is not None and self._owner() is owner and self._key == key
                    and self._solver is not None):
                return self._solver
        return None

    def keep(self, owner: object, key: tuple, solver: Any) -> None:
        with self._lock:
            self._owner, self._key, self._solver = weakref.ref(owner, self._forget), key, solver

    def _forget(self, ref: weakref.ref) -> None:
        """The owner is gone (its plan is done): the kept solver's memory goes with it."""
        if ref is self._owner:
            self._solver = None


_REUSE = _Reuse()


def solve_conic(problem: ConicProblem, solver: Solver | None = None,
                owner: object = None) -> tuple[str, np.ndarray, float]:
    """Clarabel's answer to the conic problem at the solver section's settings (default:
    params.Solver's): (status as cvxpy names it, x, solve time s).

    owner (the grid): a solver kept from the owner's last solve of the same pattern and
    settings is updated with this problem's values instead of set up again."""
    solver = Solver() if solver is None else solver
    key = _Reuse.key(problem, solver) if owner is not None else None
    kept = None if key is None else _REUSE.take(owner, key)
    if kept is not None and kept.is_data_update_allowed():
        kept.update(q=problem.q, A=problem.A, b=problem.b)
    else:
        cones = [clarabel.NonnegativeConeT(problem.n_nonneg)] if problem.n_nonneg else []
        cones += [clarabel.SecondOrderConeT(dim) for dim in problem.soc_dims]
        width = problem.q.size
        kept = clarabel.DefaultSolver(sp.csc_matrix((width, width)), problem.q, problem.A,
                                      problem.b, cones, settings(solver))
    result = kept.solve()
    if key is not None:
        _REUSE.keep(owner, key, kept)
    return (STATUS.get(str(result.status), "solver_error"), np.asarray(result.x),
            float(result.solve_time))


def solve(request: Request) -> Solution:
    """Eq. (33) of the request by Clarabel on conic.build's data (conic.solve_with), at the
    request's solver settings, reusing the kept solver of its grid's last solve."""
    return solve_with(partial(solve_conic, solver=request.params.solver, owner=request.grid),
                      request)
