"""How flyable a plan's signals are: reversals, rates of held signals (SI units).

A reversal is a sign flip of a signal's step where both steps exceed 10 % of the signal's
bound: the zig-zag that no controller, nose-gear actuator or tyre can follow (issue 7).
"""

from __future__ import annotations

import numpy as np

REVERSAL_SHARE = 0.1  # of the bound: smaller steps do not count as a reversal


def reversals(x: np.ndarray, bound: float) -> int:
    """Number of reversals of x: consecutive steps of opposite sign, both > 10 % of bound."""
    step = np.diff(x)
    big = np.abs(step) > REVERSAL_SHARE * bound
    flip = np.sign(step[:-1]) * np.sign(step[1:]) < 0
    return int(np.sum(flip & big[:-1] & big[1:]))


def step_rates(x: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """d x / d t of a signal held over the intervals (one value and one time dt per
    interval), at the interior grid nodes: the step x_k+1 - x_k over the time between the
    intervals' midpoints, (dt_k + dt_k+1) / 2."""
    return np.diff(x) / (0.5 * (dt[:-1] + dt[1:]))
