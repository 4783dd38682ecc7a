"""Compiled inner loops of the interior-point back end (ipm.py): the assembly of the normal
matrix A^T W^-2 A and its envelope (skyline) Cholesky factorisation and solves.

The envelope of a symmetric matrix in a bandwidth-reducing order: row i of the lower triangle
is stored contiguously from its first nonzero column first[i] to the diagonal, at
val[ptr[i]:ptr[i + 1]]. The Cholesky factor has no fill outside the envelope, so it is
factored in place. Compiled with numba where it is installed (the `fast` extra); without it
the same envelope is copied to LAPACK band storage and factored with scipy's banded Cholesky.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

try:
    from numba import njit

    HAVE_NUMBA = True
except ImportError:  # the pure-numpy path below
    HAVE_NUMBA = False


PIVOT_FLOOR = 1e-13  # relative to the diagonal before elimination: a smaller pivot is lifted


def _accumulate(out: np.ndarray, slot: np.ndarray, didx: np.ndarray, coef: np.ndarray,
                dvals: np.ndarray) -> None:
    """out[slot[k]] += dvals[didx[k]] * coef[k] for every k (out zeroed by the caller)."""
    for k in range(slot.size):
        out[slot[k]] += dvals[didx[k]] * coef[k]


def _sky_factor(val: np.ndarray, ptr: np.ndarray, first: np.ndarray) -> int:
    """Cholesky L L^T of the envelope in place (row-oriented); returns the number of lifted
    pivots (near-singular directions, regularised to a large pivot)."""
    n = first.size
    lifted = 0
    for i in range(n):
        fi = first[i]
        oi = ptr[i] - fi  # L[i, j] is val[oi + j]
        for j in range(fi, i):
            fj = first[j]
            oj = ptr[j] - fj
            acc = val[oi + j]
            for k in range(max(fi, fj), j):
                acc -= val[oi + k] * val[oj + k]
            val[oi + j] = acc / val[oj + j]
        diag = val[oi + i]
        acc = diag
        for k in range(fi, i):
            acc -= val[oi + k] * val[oi + k]
        if acc <= PIVOT_FLOOR * abs(diag) or acc <= 0.0:
            acc = max(abs(diag), 1.0) * 1e16  # the direction is dropped
            lifted += 1
        val[oi + i] = np.sqrt(acc)
    return lifted


def _sky_solve(val: np.ndarray, ptr: np.ndarray, first: np.ndarray, r: np.ndarray) -> None:
    """Solve L L^T x = r in place (r becomes x)."""
    n = first.size
    for i in range(n):
        oi = ptr[i] - first[i]
        acc = r[i]
        for k in range(first[i], i):
            acc -= val[oi + k] * r[k]
        r[i] = acc / val[oi + i]
    for i in range(n - 1, -1, -1):
        oi = ptr[i] - first[i]
        xi = r[i] / val[oi + i]
        r[i] = xi
        for k in range(first[i], i):
            r[k] -= val[oi + k] * xi


if HAVE_NUMBA:
    accumulate = njit(cache=True)(_accumulate)
    sky_factor = njit(cache=True)(_sky_factor)
    sky_solve = njit(cache=True)(_sky_solve)


class EnvelopeCholesky:
    """The factorisation of one normal matrix, given its envelope values; solve(r) -> x."""

    def __init__(self, val: np.ndarray, ptr: np.ndarray, first: np.ndarray,
                 band_index: tuple[np.ndarray, np.ndarray], bandwidth: int):
        self.ptr, self.first = ptr, first
        if HAVE_NUMBA:
            self.val = val
            self.lifted = sky_factor(val, ptr, first)
        else:
            # LAPACK lower band storage ab[i - j, j] = H[i, j]
            ab = np.zeros((bandwidth + 1, first.size))
            ab[band_index] = val
            self.ab = sla.cholesky_banded(ab, lower=True, check_finite=False)
            self.lifted = 0

    def solve(self, r: np.ndarray) -> np.ndarray:
        if HAVE_NUMBA:
            x = r.copy()
            sky_solve(self.val, self.ptr, self.first, x)
            return x
        return sla.cho_solve_banded((self.ab, True), r, check_finite=False)


def assemble(nval: int, slot: np.ndarray, didx: np.ndarray, coef: np.ndarray,
             dvals: np.ndarray) -> np.ndarray:
    """The envelope values sum_k dvals[didx[k]] coef[k] at slot[k]."""
    if HAVE_NUMBA:
        out = np.zeros(nval)
        accumulate(out, slot, didx, coef, dvals)
        return out
    return np.bincount(slot, weights=dvals[didx] * coef, minlength=nval)
