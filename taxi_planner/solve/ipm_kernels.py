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

from ..compiled import HAVE_NUMBA, compiled

USE_COMPILED = HAVE_NUMBA  # read at each call: the tests switch it off to check the numpy path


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


# The cone operations, cone by cone (the numpy path in ipm._Cones does them with segment
# sums). Rows: nn nonnegative, then cone c at nn + starts[c] .. + dims[c]; wbar and the
# cone-part vectors indexed from the first cone row.


def _w_apply(nn, starts, dims, w_nn, wbar, eta, v, out, inverse):
    """out = W v (or W^-1 v): diag(w_nn), and per cone eta [[w0, w1^T], [w1, I + w1 w1^T /
    (1 + w0)]] (the inverse: w1 -> -w1, eta -> 1 / eta)."""
    for i in range(nn):
        out[i] = v[i] / w_nn[i] if inverse else v[i] * w_nn[i]
    sg = -1.0 if inverse else 1.0
    for c in range(starts.size):
        o, r0, k = starts[c], nn + starts[c], dims[c]
        w0, v0 = wbar[o], v[r0]
        dot = 0.0
        for j in range(1, k):
            dot += wbar[o + j] * v[r0 + j]
        sc = 1.0 / eta[c] if inverse else eta[c]
        coef = sg * v0 + dot / (1.0 + w0)
        out[r0] = sc * (w0 * v0 + sg * dot)
        for j in range(1, k):
            out[r0 + j] = sc * (v[r0 + j] + coef * wbar[o + j])


def _cone_det(x, r0, k):
    """x0^2 - ||x1||^2 of the cone at rows r0 .. r0 + k, and x0."""
    nrm = 0.0
    for j in range(1, k):
        nrm += x[r0 + j] * x[r0 + j]
    nrm = np.sqrt(nrm)
    return (x[r0] - nrm) * (x[r0] + nrm)


def _scaling(nn, starts, dims, s, z, w_nn, wbar, eta, lam):
    """The NT scaling at (s, z) into w_nn, wbar, eta, and lam = W z."""
    for i in range(nn):
        w_nn[i] = np.sqrt(s[i] / z[i])
    for c in range(starts.size):
        o, r0, k = starts[c], nn + starts[c], dims[c]
        ds, dz = np.sqrt(_cone_det(s, r0, k)), np.sqrt(_cone_det(z, r0, k))
        dot = 0.0
        for j in range(k):
            dot += s[r0 + j] * z[r0 + j]
        gamma = np.sqrt(0.5 * (1.0 + dot / (ds * dz)))
        wbar[o] = (s[r0] / ds + z[r0] / dz) / (2.0 * gamma)
        for j in range(1, k):
            wbar[o + j] = (s[r0 + j] / ds - z[r0 + j] / dz) / (2.0 * gamma)
        eta[c] = np.sqrt(ds / dz)
    _w_apply(nn, starts, dims, w_nn, wbar, eta, z, lam, False)


def _dvals(nn, starts, dims, w_nn, wbar, eta, out):
    """The entries of W^-2: 1 / w_nn^2, then each cone's upper triangle (row by row) of
    (2 u u^T - J) / eta^2, u = J wbar."""
    for i in range(nn):
        out[i] = 1.0 / (w_nn[i] * w_nn[i])
    p = nn
    for c in range(starts.size):
        o, k = starts[c], dims[c]
        e2 = 1.0 / (eta[c] * eta[c])
        for a in range(k):
            ua = wbar[o] if a == 0 else -wbar[o + a]
            for bb in range(a, k):
                ub = wbar[o] if bb == 0 else -wbar[o + bb]
                jab = 0.0
                if a == bb:
                    jab = 1.0 if a == 0 else -1.0
                out[p] = (2.0 * ua * ub - jab) * e2
                p += 1


def _jprod(nn, starts, dims, u, v, out):
    """Jordan product u o v: elementwise, and per cone (u^T v, u0 v1 + v0 u1)."""
    for i in range(nn):
        out[i] = u[i] * v[i]
    for c in range(starts.size):
        r0, k = nn + starts[c], dims[c]
        dot = 0.0
        for j in range(k):
            dot += u[r0 + j] * v[r0 + j]
        for j in range(1, k):
            out[r0 + j] = u[r0] * v[r0 + j] + v[r0] * u[r0 + j]
        out[r0] = dot


def _jdiv(nn, starts, dims, lam, r, out):
    """x with lam o x = r."""
    for i in range(nn):
        out[i] = r[i] / lam[i]
    for c in range(starts.size):
        r0, k = nn + starts[c], dims[c]
        l0 = lam[r0]
        dot = 0.0
        for j in range(1, k):
            dot += lam[r0 + j] * r[r0 + j]
        x0 = (l0 * r[r0] - dot) / _cone_det(lam, r0, k)
        for j in range(1, k):
            out[r0 + j] = (r[r0 + j] - x0 * lam[r0 + j]) / l0
        out[r0] = x0


def _max_step(nn, starts, dims, x, d):
    """The largest alpha with x + alpha d in K (x interior); inf if unbounded."""
    alpha = np.inf
    for i in range(nn):
        if d[i] < 0.0:
            alpha = min(alpha, -x[i] / d[i])
    for c in range(starts.size):
        r0, k = nn + starts[c], dims[c]
        a = _cone_det(d, r0, k)
        if d[r0] >= 0.0 and a >= 0.0:
            continue
        cc = _cone_det(x, r0, k)
        bq = x[r0] * d[r0]
        for j in range(1, k):
            bq -= x[r0 + j] * d[r0 + j]
        sq = np.sqrt(max(bq * bq - a * cc, 0.0))
        root = (bq + sq) / -a if bq > 0.0 else cc / (sq - bq)
        alpha = min(alpha, max(root, 0.0))
    return alpha


def _interior(nn, starts, dims, x):
    """Whether x is strictly inside K."""
    for i in range(nn):
        if not x[i] > 0.0:
            return False
    for c in range(starts.size):
        r0 = nn + starts[c]
        if not (x[r0] > 0.0 and _cone_det(x, r0, dims[c]) > 0.0):
            return False
    return True


def _csr_matvec(indptr, indices, data, x, out):
    for i in range(indptr.size - 1):
        acc = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            acc += data[p] * x[indices[p]]
        out[i] = acc


def _inf_norm(v):
    acc = 0.0
    for i in range(v.size):
        acc = max(acc, abs(v[i]))
    return acc


def _scaled(cones, scaled, v, out, tmp, inverse):
    """out = W^-2 v as W^-1 (W^-1 v) (better conditioned than W^-2's entries), or W^2 v;
    W = I unless scaled."""
    nn, starts, dims, w_nn, wbar, eta = cones
    if scaled:
        _w_apply(nn, starts, dims, w_nn, wbar, eta, v, tmp, inverse)
        _w_apply(nn, starts, dims, w_nn, wbar, eta, tmp, out, inverse)
    else:
        out[:] = v


def _woodbury(u, v, s_inv, y):
    """y -= V S^-1 U^T y: the dense rows' low-rank term (ipm._Normal.factor)."""
    k = u.shape[1]
    if k == 0:
        return
    t = np.zeros(k)
    for j in range(k):
        for i in range(y.size):
            t[j] += u[i, j] * y[i]
    w = np.zeros(k)
    for a in range(k):
        for j in range(k):
            w[a] += s_inv[a, j] * t[j]
    for i in range(y.size):
        for a in range(k):
            y[i] -= v[i, a] * w[a]


def _ksolve(a_mat, at_mat, cones, scaled, fac, r1, r2, refine_steps, rel_tol):
    """[[0, A^T], [A, -W^2]] [dx; dz] = [r1; r2] by the normal equations
    H dx = r1 + A^T W^-2 r2, dz = W^-2 (A dx - r2), H = A^T W^-2 A, with fac the envelope
    factor of the assembled and regularised H (plus its dense rows' low-rank term); refined
    on the residuals of both rows until they are rel_tol of the right-hand side or stop
    decreasing."""
    a_ptr, a_idx, a_val = a_mat
    t_ptr, t_idx, t_val = at_mat
    val, ptr, first, perm, wu, wv, ws = fac
    n, m = r1.size, r2.size
    tm, tm2, am = np.empty(m), np.empty(m), np.empty(m)
    dx, dz, e1, e2 = np.zeros(n), np.zeros(m), r1.copy(), r2.copy()
    cx, adx = np.empty(n), np.zeros(m)
    scale = max(max(_inf_norm(r1), _inf_norm(r2)), 1e-300)
    last = np.inf
    for step in range(refine_steps + 1):
        # the correction for the residual (e1, e2)
        _scaled(cones, scaled, e2, tm, tm2, True)
        _csr_matvec(t_ptr, t_idx, t_val, tm, cx)
        cx += e1
        y = cx[perm]  # the envelope's order
        _sky_solve(val, ptr, first, y)
        _woodbury(wu, wv, ws, y)
        cx[perm] = y
        dx += cx
        _csr_matvec(a_ptr, a_idx, a_val, cx, am)
        adx += am  # A dx, kept up to date
        am -= e2
        _scaled(cones, scaled, am, tm, tm2, True)
        dz += tm
        if step == refine_steps:
            break
        _csr_matvec(t_ptr, t_idx, t_val, dz, e1)
        for i in range(n):
            e1[i] = r1[i] - e1[i]
        _scaled(cones, scaled, dz, tm, tm2, False)
        for i in range(m):
            e2[i] = r2[i] - adx[i] + tm[i]
        err = max(_inf_norm(e1), _inf_norm(e2))
        if err <= rel_tol * scale or err > last:
            break
        last = err
    return dx, dz


if HAVE_NUMBA:
    accumulate = compiled(_accumulate)
    sky_factor = compiled(_sky_factor)
    _sky_solve = compiled(_sky_solve)
    sky_solve = _sky_solve
    _w_apply = compiled(_w_apply)
    _cone_det = compiled(_cone_det)
    scaling = compiled(_scaling)
    dvals = compiled(_dvals)
    jprod = compiled(_jprod)
    jdiv = compiled(_jdiv)
    max_step = compiled(_max_step)
    interior = compiled(_interior)
    w_apply = _w_apply
    _woodbury = compiled(_woodbury)
    _csr_matvec = compiled(_csr_matvec)
    csr_matvec = _csr_matvec
    _scaled = compiled(_scaled)
    _inf_norm = compiled(_inf_norm)
    ksolve = compiled(_ksolve)


class EnvelopeCholesky:
    """The factorisation of one normal matrix, given its envelope values; solve(r) -> x."""

    def __init__(self, val: np.ndarray, ptr: np.ndarray, first: np.ndarray,
                 band_index: tuple[np.ndarray, np.ndarray], bandwidth: int):
        self.ptr, self.first = ptr, first
        if USE_COMPILED:
            self.val = val
            self.lifted = sky_factor(val, ptr, first)
        else:
            # LAPACK lower band storage ab[i - j, j] = H[i, j]
            ab = np.zeros((bandwidth + 1, first.size))
            ab[band_index] = val
            self.ab = sla.cholesky_banded(ab, lower=True, check_finite=False)
            self.lifted = 0

    def solve(self, r: np.ndarray) -> np.ndarray:
        if USE_COMPILED:
            x = r.copy()
            sky_solve(self.val, self.ptr, self.first, x)
            return x
        return sla.cho_solve_banded((self.ab, True), r, check_finite=False)


def assemble(nval: int, slot: np.ndarray, didx: np.ndarray, coef: np.ndarray,
             dvals: np.ndarray) -> np.ndarray:
    """The envelope values sum_k dvals[didx[k]] coef[k] at slot[k]."""
    if USE_COMPILED:
        out = np.zeros(nval)
        accumulate(out, slot, didx, coef, dvals)
        return out
    return np.bincount(slot, weights=dvals[didx] * coef, minlength=nval)
