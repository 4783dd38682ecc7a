"""Eq. (33) as plain conic data: min q^T x s.t. A x + s = b, s in K (cones.ConicProblem),
built with scipy.sparse from one builder per constraint family (solve.constraints).

The formulation (solve.constraints.formulation: the staggered discretisation, the scaling of
model notes 6) with the equalities eliminated by substitution, so that the cone K is only a
nonnegative orthant and second-order cones:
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

from ..model.vehicle import EffortMap
from .affine import Affine
from .cones import ConeBuilder, ConicProblem
from .constraints import (
    deadlines,
    efforts,
    objective,
    power,
    rates,
    reversals,
    steering,
    thermal,
)
from .constraints.formulation import Formulation, scales, variables
from .problem import Request, Solution, failed

__all__ = ["ConicProblem", "ConicSolver", "Readout", "build", "solve_with", "valid_effort_map"]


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


def build(request: Request) -> tuple[ConicProblem, Readout]:
    """Eq. (33) of the request as conic data, and how to read its Solution: the families'
    rows in a fixed order (which fixes the variables' and rows' order in the problem)."""
    cones, scale = ConeBuilder(), scales(request)
    v = variables(request, cones, scale)
    f = Formulation(request=request, cones=cones, scales=scale, v=v,
                    efforts=efforts.effort_rows(request, v, scale), caps=power.caps(request))
    efforts.add(f)  # (34), (11), the nose-gear bound, the sideslip's trust region
    power.add(f)  # (28) or (12)
    costs = objective.add_costs(f)  # (30) and its epigraphs, the drive fuel of (32)
    thermal.add(f)  # (29), (13)
    rates.add(f)  # jerk, start jerk
    steering.add(f)  # (4), its rate
    reversals.add(f)
    deadlines.add(f)
    scaled = objective.add(f, costs)  # (32) idling to the slot, (33), weights, smoothing
    readout = Readout(quantities=f.quantities, limit_names=tuple(f.slacks),
                      elastic=request.elastic is not None, free=v.sideslip is not None,
                      heat=request.heat_limit is not None)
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
