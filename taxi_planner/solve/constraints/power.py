"""The power family of eq. (33): the power line (28), or the tangents of the exact power
limit (12), on each wheel's torque at both ends' speeds of every interval."""

from __future__ import annotations

import numpy as np

from ..problem import Request, power_caps
from .formulation import Formulation


def caps(request: Request) -> list[tuple[np.ndarray, np.ndarray]]:
    """The power limit's caps per wheel (left, right), c0 - k b at each node (N m; eq. 28 or
    the tangents of eq. 12 at request.tangent_at; problem.power_caps)."""
    return power_caps(request.grid, request.params, request.tangent_at)


def add(f: Formulation) -> None:
    """|T| <= the cap at both ends' b of each interval, per wheel, where the cap can bind.

    The caps and the rows they make redundant: b lies in [0, speed limit^2] at every node,
    and a cap falls with b, so where the cap at the node's speed limit is at least T_max the
    torque bound (11) implies that node's cap rows, and where the cap at standstill is below
    T_max at one end of an interval that end's cap rows imply the interval's torque bound
    (solve.constraints.efforts). Either is left out: the same feasible set with fewer rows
    (about 10 % of a default-model problem's), and the two never leave out each other.
    """
    grid, cones, v, e, t_ref = f.request.grid, f.cones, f.v, f.efforts, f.scales.t_ref
    # the power limit holds at both ends' speeds of each interval: for a torque held over the
    # interval that is the whole interval (the speed is monotone in it). Eq. (28), the power
    # line, applied to driving and braking as in (33); or eq. (12) with the wheel speeds
    # (1 -/+ a kappa) v / R_R, as tangents at tangent_at (problem.power_tangent)
    for tt, (c0, k) in zip((e.torque_l, e.torque_r), f.caps):
        cap = (c0 - k * v.b) / t_ref
        needed = c0 - k * grid.speed_limit**2 < t_ref
        cones.abs_le_where(tt, cap[:-1] + v.sigma, needed[:-1])
        cones.abs_le_where(tt, cap[1:] + v.sigma, needed[1:])
