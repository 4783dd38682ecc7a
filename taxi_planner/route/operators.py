"""Discretisation operators on a route grid: difference matrices and quadrature weights.

They belong to the grid s (metres along the path), not to any model or solver. The planner's
discretisation is staggered (one step): speeds and sideslip live at the grid nodes, the
efforts on the intervals between them; `interval_*` map node values to the intervals.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def midpoints(s: np.ndarray) -> np.ndarray:
    """The mean of each interval's end values: the midpoints of a grid s, or the midpoint
    values of a function linear over each interval (numpy arrays)."""
    return 0.5 * (s[:-1] + s[1:])


def interval_derivative_matrix(s: np.ndarray) -> sp.csr_matrix:
    """(n-1) x n: d/ds per interval, (x_i+1 - x_i) / ds_i (the exact slope of a function
    linear over the interval)."""
    m = s.size - 1
    k = np.arange(m)
    h = np.diff(s)
    return sp.csr_matrix((np.concatenate([-1.0 / h, 1.0 / h]),
                          (np.tile(k, 2), np.concatenate([k, k + 1]))), shape=(m, s.size))


def interval_second_derivative_matrix(s: np.ndarray) -> sp.csr_matrix:
    """(n-1) x n: d2/ds2 per interval, the difference of the neighbouring intervals' slopes
    over the distance of their midpoints (one-sided at the first and last interval; zero on a
    grid of a single interval)."""
    m = s.size - 1
    if m < 2:
        return sp.csr_matrix((m, s.size))
    slope = interval_derivative_matrix(s)
    mid = midpoints(s)
    k = np.arange(m)
    lo, hi = np.maximum(k - 1, 0), np.minimum(k + 1, m - 1)
    diff = sp.csr_matrix((np.concatenate([-1.0 / (mid[hi] - mid[lo]), 1.0 / (mid[hi] - mid[lo])]),
                          (np.tile(k, 2), np.concatenate([lo, hi]))), shape=(m, m))
    return (diff @ slope).tocsr()

