"""The reversals family of eq. (33): no step back of more than 10 % of the bound right after
a step forward, of F_yf and of T_r - T_l, on the steps of earlier iterates' reversals
(LimitRows.reversal; elastic)."""

from __future__ import annotations

from ..problem import REVERSAL_ROW_SHARE
from .formulation import Formulation


def add(f: Formulation) -> None:
    """The reversal rows of each signal that has steps."""
    reversal, e = f.limits.reversal, f.efforts
    if reversal is None:
        return
    # d (x_k+1 - x_k) >= -10 % of the bound on the steps of earlier reversals
    # (model.flyability.reversal_rows); scaled, the bound is 1
    for name, x, (steps, dirs) in zip(("reversal_nose_force", "reversal_torque"),
                                      (e.nose, e.torque_r - e.torque_l), reversal):
        if steps.size:
            f.cones.nonneg(dirs * (x[steps + 1] - x[steps]) + REVERSAL_ROW_SHARE
                           + f.slack(name, steps.size))
