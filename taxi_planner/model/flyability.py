"""How flyable a plan's signals are: reversals, rates of held signals (SI units).

A reversal is a sign flip of a signal's step where both steps exceed 10 % of the signal's
bound: the zig-zag that no controller, nose-gear actuator or tyre can follow.
"""

from __future__ import annotations

import numpy as np

from ..route.operators import midpoints

REVERSAL_SHARE = 0.1  # of the bound: smaller steps do not count as a reversal


def reversal_steps(x: np.ndarray, bound: float) -> np.ndarray:
    """Indices j where steps j and j+1 of x (x_j+1 - x_j, x_j+2 - x_j+1) form a reversal:
    opposite signs, both > 10 % of bound."""
    step = np.diff(x)
    big = np.abs(step) > REVERSAL_SHARE * bound
    flip = np.sign(step[:-1]) * np.sign(step[1:]) < 0
    return np.flatnonzero(flip & big[:-1] & big[1:])


def reversals(x: np.ndarray, bound: float) -> int:
    """Number of reversals of x: consecutive steps of opposite sign, both > 10 % of bound."""
    return int(reversal_steps(x, bound).size)


def reversal_rows(x: np.ndarray, bound: float) -> set[tuple[int, float]]:
    """Linear rows that rule out the reversals of x: pairs (step k, direction d) for the row
    d (x_k+1 - x_k) >= -10 % of bound. Of each reversal's two steps the smaller one gets the
    row, held against the larger one's direction: the reversal becomes a step and a plateau
    (or a small step back), and nothing else is asked of the signal."""
    step = np.diff(x)
    rows = set()
    for j in reversal_steps(x, bound):
        if abs(step[j]) >= abs(step[j + 1]):
            rows.add((int(j + 1), float(np.sign(step[j]))))
        else:
            rows.add((int(j), float(np.sign(step[j + 1]))))
    return rows


def step_rates(x: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """d x / d t of a signal held over the intervals (one value and one time dt per
    interval), at the interior grid nodes: the step x_k+1 - x_k over the time between the
    intervals' midpoints, (dt_k + dt_k+1) / 2."""
    return np.diff(x) / midpoints(dt)
