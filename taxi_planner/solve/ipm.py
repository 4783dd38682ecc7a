"""A primal-dual interior-point method for conic programs whose normal matrix is banded.

    minimise q^T x  subject to  A x + s = b,  s in K = R+^n_nonneg x SOC(k_1) x SOC(k_2) ...

(rows in that order; each second-order cone's first row is its t: t >= ||rest||). There are
no equality rows. The planning problem has this form once its equalities are eliminated, and
every one of its rows couples grid neighbours only, so A^T W^-2 A (W the Nesterov-Todd
scaling: diagonal on the nonnegative rows, a dense k x k block per cone) is banded after a
bandwidth-reducing order of the variables (reverse Cuthill-McKee, computed once per problem).

The method is the homogeneous self-dual embedding with Mehrotra's predictor-corrector and
Nesterov-Todd scaling, as in ECOS and Clarabel (for P = 0):

    A^T z + q tau = 0,   A x + s - b tau = 0,   q^T x + b^T z + kappa = 0,
    s in K, z in K*, tau, kappa >= 0,

with infeasibility certificates from the embedding, and Clarabel's termination rules and
tolerance names (tol_gap_abs, tol_gap_rel, tol_feas, tol_infeas_*, the reduced tolerances
for 'optimal_inaccurate'). Each Newton step solves the KKT system [[0, A^T], [A, -W^2]]
through its normal equations (A^T W^-2 A + delta I) dx = r, factored with an envelope
Cholesky (ipm_kernels), with iterative refinement against the unregularised system.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from . import ipm_kernels as kernels
from .ipm_kernels import EnvelopeCholesky, assemble


@dataclass(frozen=True)
class IpmSettings:
    """Tolerances as Clarabel names them (its defaults); the planner uses 1e-6, 1e-6, 1e-7."""

    tol_gap_abs: float = 1e-8
    tol_gap_rel: float = 1e-8
    tol_feas: float = 1e-8
    tol_infeas_abs: float = 1e-8
    tol_infeas_rel: float = 1e-8
    reduced_tol_gap_abs: float = 5e-5
    reduced_tol_gap_rel: float = 5e-5
    reduced_tol_feas: float = 1e-4
    reduced_tol_infeas_abs: float = 5e-5
    reduced_tol_infeas_rel: float = 5e-5
    max_iter: int = 200
    max_step_fraction: float = 0.99
    static_regularization: float = 1e-11  # delta on the normal matrix diagonal
    refine_steps: int = 4  # at most; it stops when the residual is refine_rel_tol
    refine_rel_tol: float = 1e-10  # of the KKT right-hand side largest entry
    refine_below: float = 1e-3  # refined solves once the gap or a residual is below it
    stall_iterations: int = 5  # stop when the best iterate has not improved for this many


@dataclass(frozen=True)
class IpmResult:
    """status: 'optimal', 'optimal_inaccurate', 'infeasible', 'unbounded' (and their
    '_inaccurate' forms), 'max_iterations' or 'numerical_error'. x, s, z: the primal
    solution, its slack and the duals (scaled by 1/tau where optimal; the normalised
    certificate where infeasible or unbounded). Times in seconds."""

    status: str
    x: np.ndarray
    s: np.ndarray
    z: np.ndarray
    objective: float
    iterations: int
    solve_time: float
    setup_time: float


def _pattern_key(A: sp.csr_matrix, n_nonneg: int, soc_dims: np.ndarray) -> tuple:
    return (A.shape, n_nonneg, soc_dims.tobytes(), hash(A.indptr.tobytes()),
            hash(A.indices.tobytes()))


_ANALYSED: dict = {}
DENSE_ROW = 64  # nonzeros: a nonnegative row with more (and 8x the median) is dense


class _Normal:
    """The pattern of A^T D A for a block-diagonal D (1 x 1 per nonnegative row, k x k per
    cone) in a bandwidth-reducing order, and the map from (D entry, A nonzero pair) to the
    envelope slots, so that each assembly is one pass."""

    def __init__(self, A: sp.csr_matrix, n_nonneg: int, soc_dims: np.ndarray):
        n, m = A.shape[1], A.shape[0]
        self.n_nonneg = n_nonneg
        row = np.repeat(np.arange(m), np.diff(A.indptr))
        col = A.indices
        self.indptr, self.indices = A.indptr.copy(), A.indices.copy()
        # block of each row: the nonnegative rows one each, then one per cone
        cone_of = np.repeat(np.arange(soc_dims.size), soc_dims)
        block = np.concatenate([np.arange(n_nonneg), n_nonneg + cone_of])
        blk = block[row]
        nblk = n_nonneg + soc_dims.size
        cnt = np.bincount(blk, minlength=nblk)
        bstart = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        # dense nonnegative rows (a budget over the whole route, eq. 29) would fill the
        # normal matrix: they are left out of it and added back as a low-rank term
        row_nnz = np.diff(A.indptr)
        dense = (np.arange(m) < n_nonneg) & (row_nnz > max(DENSE_ROW, 8 * np.median(row_nnz)))
        self.dense = np.flatnonzero(dense)
        reps = np.where(dense[row], 0, cnt[blk])
        e1 = np.repeat(np.arange(row.size), reps)
        within = np.arange(e1.size) - np.repeat(np.cumsum(reps) - reps, reps)
        e2 = bstart[blk[e1]] + within
        # order: reverse Cuthill-McKee on the pattern of the normal matrix
        pattern = sp.csr_matrix((np.ones(e1.size), (col[e1], col[e2])), shape=(n, n))
        perm = reverse_cuthill_mckee(pattern + sp.eye(n, format="csr"), symmetric_mode=True)
        pos = np.empty(n, dtype=np.int64)
        pos[perm] = np.arange(n)
        pi, pj = pos[col[e1]], pos[col[e2]]
        keep = pi >= pj
        e1, e2, pi, pj = e1[keep], e2[keep], pi[keep], pj[keep]
        # index of each pair's D entry: the nonnegative rows' diagonal, then each cone's
        # upper triangle (a <= b) row by row
        r1, r2 = row[e1], row[e2]
        soc_start = n_nonneg + np.cumsum(soc_dims) - soc_dims
        tri = soc_dims * (soc_dims + 1) // 2
        tri_base = n_nonneg + np.cumsum(tri) - tri
        is_soc = r1 >= n_nonneg
        c = block[r1] - n_nonneg
        c = np.where(is_soc, c, 0)
        lo = np.minimum(r1, r2) - soc_start[c] if soc_dims.size else r1
        hi = np.maximum(r1, r2) - soc_start[c] if soc_dims.size else r1
        k = soc_dims[c] if soc_dims.size else r1
        soc_idx = (tri_base[c] + lo * k - lo * (lo - 1) // 2 + (hi - lo)) if soc_dims.size else r1
        didx = np.where(is_soc, soc_idx, r1)
        self.ndval = n_nonneg + int(tri.sum())
        # the envelope: row i from its first coupled column to the diagonal
        first = np.arange(n)
        np.minimum.at(first, pi, pj)
        length = np.arange(n) - first + 1
        ptr = np.concatenate([[0], np.cumsum(length)])
        slot = ptr[pi] + (pj - first[pi])
        key, inverse = np.unique(slot * self.ndval + didx, return_inverse=True)
        self.slot = (key // self.ndval).astype(np.int64)
        self.didx = (key % self.ndval).astype(np.int64)
        self.inverse = inverse.ravel()
        self.pairs = (e1, e2, key.size)
        self.perm, self.pos = perm, pos
        self.set_values(A)
        self.first, self.ptr = first.astype(np.int64), ptr.astype(np.int64)
        self.nval = int(ptr[-1])
        self.diag = ptr[1:] - 1
        entry_row = np.repeat(np.arange(n), length)
        entry_col = np.arange(self.nval) - np.repeat(ptr[:-1], length) + np.repeat(first, length)
        self.band_index = (entry_row - entry_col, entry_col)
        self.bandwidth = int((length - 1).max()) if n else 0
        # the D entries of the cones' upper triangles: rows a, b and their cone
        self.tri_cone = np.repeat(np.arange(soc_dims.size), tri)
        local = np.arange(self.tri_cone.size) - np.repeat(np.cumsum(tri) - tri, tri)
        ka = np.zeros(local.size, dtype=np.int64)
        kb = np.zeros(local.size, dtype=np.int64)
        dim_of = soc_dims[self.tri_cone]
        for dim in np.unique(soc_dims):  # numpy's upper triangle is row by row, as D's
            at = dim_of == dim
            ta, tb = np.triu_indices(dim)
            ka[at], kb[at] = ta[local[at]], tb[local[at]]
        self.tri_a = ka + soc_start[self.tri_cone]
        self.tri_b = kb + soc_start[self.tri_cone]
        self.tri_j = np.where(self.tri_a == self.tri_b,
                              np.where(self.tri_a == soc_start[self.tri_cone], 1.0, -1.0), 0.0)

    def set_values(self, A: sp.csr_matrix) -> None:
        """A's values (of the analysed pattern): the coefficients of the pairs, and the
        dense rows in the envelope's order of the columns."""
        e1, e2, size = self.pairs
        self.coef = np.bincount(self.inverse, weights=A.data[e1] * A.data[e2], minlength=size)
        self.dense_rows = np.ascontiguousarray(A[self.dense].toarray()[:, self.perm].T)

    @classmethod
    def of(cls, A: sp.csr_matrix, n_nonneg: int, soc_dims: np.ndarray) -> _Normal:
        """The analysis of A's pattern, reused while the pattern repeats (the planner's
        sequential loop poses the same pattern with new values)."""
        key = _pattern_key(A, n_nonneg, soc_dims)
        cached = _ANALYSED.get(key)
        if cached is None or not (np.array_equal(cached.indptr, A.indptr)
                                  and np.array_equal(cached.indices, A.indices)):
            cached = cls(A, n_nonneg, soc_dims)
            _ANALYSED.clear()  # one pattern kept: the loop's
            _ANALYSED[key] = cached
        else:
            cached.set_values(A)
        return cached

    def factor(self, dvals: np.ndarray, delta: float) -> EnvelopeCholesky:
        """The factor of A^T D A + delta I (D = W^-2 by its entries dvals)."""
        val = assemble(self.nval, self.slot, self.didx, self.coef, dvals)
        val[self.diag] += delta
        chol = EnvelopeCholesky(val, self.ptr, self.first, self.band_index, self.bandwidth)
        # the dense rows' term U U^T (U = A_d^T D_d^1/2, envelope order) by Woodbury:
        # (H + U U^T)^-1 = H^-1 - V S^-1 V^T, V = H^-1 U, S = I + U^T V
        u = self.dense_rows * np.sqrt(dvals[self.dense])
        v = np.column_stack([chol.solve(col) for col in u.T]) if u.shape[1] else u.copy()
        s_inv = np.linalg.inv(np.eye(u.shape[1]) + u.T @ v)
        chol.woodbury = (u, np.ascontiguousarray(v), s_inv)
        return chol

    def solve(self, chol: EnvelopeCholesky, r: np.ndarray) -> np.ndarray:
        out = np.empty_like(r)
        y = chol.solve(r[self.perm])
        u, v, s_inv = chol.woodbury
        if u.shape[1]:
            y -= v @ (s_inv @ (u.T @ y))
        out[self.perm] = y
        return out


class _Cones:
    """The cone K's operations on full-length row vectors: NT scaling, Jordan algebra, the
    step to the boundary. The second-order cones are handled together by segment sums."""

    def __init__(self, m: int, n_nonneg: int, soc_dims: np.ndarray):
        self.m, self.nn = m, n_nonneg
        self.dims = soc_dims
        self.starts = (np.cumsum(soc_dims) - soc_dims).astype(np.int64)
        self.cone_of = np.repeat(np.arange(soc_dims.size), soc_dims)
        self.head = np.zeros(m - n_nonneg, dtype=bool)
        self.head[self.starts] = True
        self.degree = n_nonneg + soc_dims.size
        self.e = np.zeros(m)
        self.e[:n_nonneg] = 1.0
        self.e[n_nonneg + self.starts] = 1.0

    # segment helpers on the cone part
    def _sum(self, v: np.ndarray) -> np.ndarray:
        return np.add.reduceat(v, self.starts) if self.dims.size else np.zeros(0)

    def _b(self, c: np.ndarray) -> np.ndarray:
        return c[self.cone_of]

    def _det(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """v0 and v0^2 - ||v1||^2 per cone (cone part), without cancellation."""
        v0 = v[self.starts]
        r = np.sqrt(np.maximum(self._sum(v * v) - v0 * v0, 0.0))
        return v0, (v0 - r) * (v0 + r)

    def scaling(self, s: np.ndarray, z: np.ndarray) -> None:
        """The NT scaling W with W z = W^-1 s = lambda."""
        nn = self.nn
        self.w_nn = np.sqrt(s[:nn] / z[:nn])
        if self.dims.size:
            sc, zc = s[nn:], z[nn:]
            _, ds = self._det(sc)
            _, dz = self._det(zc)
            sn, zn = sc / self._b(np.sqrt(ds)), zc / self._b(np.sqrt(dz))
            gamma = np.sqrt(0.5 * (1.0 + self._sum(sn * zn)))
            jz = np.where(self.head, zn, -zn)
            self.wbar = (sn + jz) / self._b(2.0 * gamma)
            self.eta = (ds / dz) ** 0.25
        self.lam = self.apply(z)

    def apply(self, v: np.ndarray, inverse: bool = False) -> np.ndarray:
        """W v, or W^-1 v."""
        nn = self.nn
        out = np.empty_like(v)
        out[:nn] = v[:nn] / self.w_nn if inverse else v[:nn] * self.w_nn
        if self.dims.size:
            w, vc = self.wbar, v[nn:]
            w0, v0 = w[self.starts], vc[self.starts]
            w1v1 = self._sum(w * vc) - w0 * v0
            sign = -1.0 if inverse else 1.0
            head = w0 * v0 + sign * w1v1
            coef = sign * v0 + w1v1 / (1.0 + w0)
            tail = vc + self._b(coef) * w
            scale = 1.0 / self.eta if inverse else self.eta
            tail[self.starts] = head
            out[nn:] = self._b(scale) * tail
        return out

    def w2(self, v: np.ndarray) -> np.ndarray:
        return self.apply(self.apply(v))

    def winv2(self, v: np.ndarray) -> np.ndarray:
        return self.apply(self.apply(v, True), True)

    def dvals(self, normal: _Normal) -> np.ndarray:
        """The entries of W^-2: the nonnegative rows' diagonal, then each cone's upper
        triangle of (2 u u^T - J) / eta^2 with u = J wbar (in normal's order)."""
        parts = [1.0 / self.w_nn**2]
        if self.dims.size:
            u = np.where(self.head, self.wbar, -self.wbar)
            nn = self.nn
            ua, ub = u[normal.tri_a - nn], u[normal.tri_b - nn]
            parts.append((2.0 * ua * ub - normal.tri_j) / self.eta[normal.tri_cone] ** 2)
        return np.concatenate(parts)

    def prod(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Jordan product u o v."""
        nn = self.nn
        out = u * v
        if self.dims.size:
            uc, vc = u[nn:], v[nn:]
            u0, v0 = uc[self.starts], vc[self.starts]
            tail = self._b(u0) * vc + self._b(v0) * uc
            tail[self.starts] = self._sum(uc * vc)
            out[nn:] = tail
        return out

    def div(self, lam: np.ndarray, r: np.ndarray) -> np.ndarray:
        """x with lam o x = r."""
        nn = self.nn
        out = np.empty_like(r)
        out[:nn] = r[:nn] / lam[:nn]
        if self.dims.size:
            lc, rc = lam[nn:], r[nn:]
            l0, det = self._det(lc)
            r0 = rc[self.starts]
            l1r1 = self._sum(lc * rc) - l0 * r0
            x0 = (l0 * r0 - l1r1) / det
            tail = (rc - self._b(x0) * lc) / self._b(l0)
            tail[self.starts] = x0
            out[nn:] = tail
        return out

    def max_step(self, x: np.ndarray, d: np.ndarray) -> float:
        """The largest alpha with x + alpha d in K (x interior); inf if unbounded."""
        nn = self.nn
        alpha = np.inf
        neg = d[:nn] < 0
        if np.any(neg):
            alpha = float(np.min(-x[:nn][neg] / d[:nn][neg]))
        if self.dims.size:
            xc, dc = x[nn:], d[nn:]
            x0, c = self._det(xc)
            d0, a = self._det(dc)
            bq = x0 * d0 - (self._sum(xc * dc) - x0 * d0)
            inside = (d0 >= 0) & (a >= 0)
            sq = np.sqrt(np.maximum(bq * bq - a * c, 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                root = np.where(bq > 0, (bq + sq) / -a, c / (sq - bq))
            root = np.where(inside, np.inf, np.maximum(root, 0.0))
            if root.size:
                alpha = min(alpha, float(np.min(root)))
        return alpha

    def interior(self, v: np.ndarray) -> bool:
        """Whether v is strictly inside K."""
        v0, det = self._det(v[self.nn:])
        return bool(np.all(v[:self.nn] > 0) and np.all(v0 > 0) and np.all(det > 0))

    def shift(self, v: np.ndarray) -> np.ndarray:
        """v moved into the interior along e, as CVXOPT starts: v + (1 + alpha) e where
        alpha = inf{alpha : v + alpha e in K} >= 0."""
        parts = [-v[:self.nn]]
        if self.dims.size:
            v0, _ = self._det(v[self.nn:])
            norm1 = np.sqrt(np.maximum(self._sum(v[self.nn:] ** 2) - v0**2, 0.0))
            parts.append(norm1 - v0)
        alpha = max((float(p.max()) for p in parts if p.size), default=-1.0)
        return v + (1.0 + alpha) * self.e if alpha >= -1e-8 else v


class _CompiledCones(_Cones):
    """The same operations by the compiled cone-by-cone kernels (ipm_kernels)."""

    def __init__(self, m: int, n_nonneg: int, soc_dims: np.ndarray, ndval: int):
        super().__init__(m, n_nonneg, soc_dims)
        self.ndval = ndval
        self.w_nn, self.wbar = np.ones(n_nonneg), np.zeros(m - n_nonneg)
        self.eta, self.lam = np.ones(soc_dims.size), np.zeros(m)
        self.packed = (np.int64(n_nonneg), self.starts, soc_dims, self.w_nn, self.wbar,
                       self.eta)

    def _k(self):
        return self.nn, self.starts, self.dims

    def scaling(self, s: np.ndarray, z: np.ndarray) -> None:
        kernels.scaling(*self._k(), s, z, self.w_nn, self.wbar, self.eta, self.lam)

    def apply(self, v: np.ndarray, inverse: bool = False) -> np.ndarray:
        out = np.empty_like(v)
        kernels.w_apply(*self.packed, v, out, inverse)
        return out

    def dvals(self, normal: _Normal) -> np.ndarray:
        out = np.empty(self.ndval)
        kernels.dvals(*self.packed, out)
        return out

    def prod(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        out = np.empty_like(u)
        kernels.jprod(*self._k(), u, v, out)
        return out

    def div(self, lam: np.ndarray, r: np.ndarray) -> np.ndarray:
        out = np.empty_like(r)
        kernels.jdiv(*self._k(), lam, r, out)
        return out

    def max_step(self, x: np.ndarray, d: np.ndarray) -> float:
        return kernels.max_step(*self._k(), x, d)

    def interior(self, v: np.ndarray) -> bool:
        return kernels.interior(*self._k(), v)


def _identity(v: np.ndarray) -> np.ndarray:
    return v


def _distance(measured, gap_abs_tol: float, gap_rel_tol: float, feas_tol: float) -> float:
    """How far measured (Solver.measures) is from these tolerances, in multiples of them:
    below 1 where either gap and both residuals are within them."""
    gap_abs, gap_rel, res_p, res_d = measured
    return max(min(gap_abs / gap_abs_tol, gap_rel / gap_rel_tol), res_p / feas_tol,
               res_d / feas_tol)


def _inf(v: np.ndarray) -> float:
    return float(np.max(np.abs(v))) if v.size else 0.0


class _Solver:
    """One problem's data, its factorisation structure and the embedding's iterate."""

    def __init__(self, q, A: sp.csr_matrix, b, n_nonneg: int, soc: np.ndarray,
                 st: IpmSettings):
        self.q, self.A, self.b, self.st = q, A, b, st
        self.m, self.n = A.shape
        self.At = A.T.tocsr()
        self.normal = _Normal.of(A, n_nonneg, soc)
        self.compiled = kernels.USE_COMPILED
        self.cones = (_CompiledCones(self.m, n_nonneg, soc, self.normal.ndval)
                      if self.compiled else _Cones(self.m, n_nonneg, soc))
        self.a_mat = (A.indptr.astype(np.int64), A.indices.astype(np.int64), A.data)
        self.at_mat = (self.At.indptr.astype(np.int64), self.At.indices.astype(np.int64),
                       self.At.data)
        self.perm = self.normal.perm.astype(np.int64)
        self.norm_q, self.norm_b = _inf(q), _inf(b)
        self.refine = True  # the start's solves; then off until run turns it on

    def times(self, x: np.ndarray, transpose: bool = False) -> np.ndarray:
        """A x (or A^T x)."""
        if not self.compiled:
            return self.At @ x if transpose else self.A @ x
        mat = self.at_mat if transpose else self.a_mat
        out = np.empty(mat[0].size - 1)
        kernels.csr_matvec(*mat, x, out)
        return out

    def ksolve(self, chol: EnvelopeCholesky, scaled: bool, r1, r2):
        """[[0, A^T], [A, -W^2]] [dx; dz] = [r1; r2] by the normal equations (W = I unless
        scaled), refined on both rows' residuals while self.refine."""
        st, normal, A, At = self.st, self.normal, self.A, self.At
        steps = st.refine_steps if self.refine else 0
        if self.compiled:
            return kernels.ksolve(self.a_mat, self.at_mat, self.cones.packed, scaled,
                                  (chol.val, normal.ptr, normal.first, self.perm,
                                   *chol.woodbury), r1, r2,
                                  steps, st.refine_rel_tol)
        winv2 = self.cones.winv2 if scaled else _identity
        w2 = self.cones.w2 if scaled else _identity
        dx, dz, e1, e2 = np.zeros(self.n), np.zeros(self.m), r1, r2
        scale, last = max(_inf(r1), _inf(r2), 1e-300), np.inf
        for step in range(steps + 1):
            cx = normal.solve(chol, e1 + At @ winv2(e2))
            dx += cx
            dz += winv2(A @ cx - e2)
            if step == steps:
                break
            e1, e2 = r1 - At @ dz, r2 - A @ dx + w2(dz)
            err = max(_inf(e1), _inf(e2))
            if err <= st.refine_rel_tol * scale or err > last:
                break
            last = err
        return dx, dz

    def start(self):
        """Least-squares x and least-norm z (W = I), moved into the cone; tau = kappa = 1."""
        normal, cones = self.normal, self.cones
        dv = np.concatenate([np.ones(normal.n_nonneg),
                             (normal.tri_a == normal.tri_b).astype(float)])
        chol = normal.factor(dv, self.st.static_regularization)
        x, z0 = self.ksolve(chol, False, np.zeros(self.n), self.b)
        _, z = self.ksolve(chol, False, -self.q, np.zeros(self.m))
        return x, cones.shift(-z0), cones.shift(z), 1.0, 1.0

    def measures(self, x, s, z, tau, rx, rz) -> tuple[float, float, float, float]:
        """The iterate's absolute and relative duality gap and its primal and dual residuals,
        normalised as Clarabel's termination tests take them."""
        q, b = self.q, self.b
        xs, ss, zs = x / tau, s / tau, z / tau
        pcost, dcost = q @ xs, -(b @ zs)
        gap_abs = abs(pcost - dcost)
        gap_rel = gap_abs / max(1.0, min(abs(pcost), abs(dcost)))
        res_p = _inf(rz) / tau / max(1.0, self.norm_b + _inf(xs) + _inf(ss))
        res_d = _inf(rx) / tau / max(1.0, self.norm_q + _inf(xs) + _inf(zs))
        return gap_abs, gap_rel, res_p, res_d

    def check(self, x, s, z, measured, reduced: bool) -> str | None:
        """Clarabel's termination tests on the iterate (measured: its measures); a status
        or None."""
        st, q, b = self.st, self.q, self.b
        tol = (st.reduced_tol_gap_abs, st.reduced_tol_gap_rel, st.reduced_tol_feas,
               st.reduced_tol_infeas_abs, st.reduced_tol_infeas_rel) if reduced else (
            st.tol_gap_abs, st.tol_gap_rel, st.tol_feas, st.tol_infeas_abs, st.tol_infeas_rel)
        if _distance(measured, *tol[:3]) < 1.0:
            return "optimal"
        inf_abs, inf_rel = tol[3:]
        # certificates: A^T z = 0, b^T z < 0 (primal infeasible); A x + s = 0, q^T x < 0
        bz, qx = b @ z, q @ x
        if bz < 0 and -bz > inf_abs * max(1.0, _inf(z)) and \
                _inf(self.times(z, True)) < -inf_rel * bz:
            return "infeasible"
        if qx < 0 and -qx > inf_abs * max(1.0, _inf(x)) and \
                _inf(self.times(x) + s) < -inf_rel * qx:
            return "unbounded"
        return None

    def direction(self, chol, it, x1, z1, denom, d_x, d_z, d_tau, d_s, d_kappa):
        """The Newton step for the right-hand sides (d_x, d_z, d_tau, d_s, d_kappa), with
        the tau column's solve (x1, z1) eliminated as in ECOS."""
        cones, q, b = self.cones, self.q, self.b
        _, _, _, tau, kappa = it
        ws = cones.apply(cones.div(cones.lam, d_s))  # W (lambda \ d_s)
        x2, z2 = self.ksolve(chol, True, d_x, d_z - ws)
        dtau = (d_tau - d_kappa / tau - q @ x2 - b @ z2) / denom
        dz = z2 + dtau * z1
        dkappa = (d_kappa - kappa * dtau) / tau
        return x2 + dtau * x1, ws - cones.w2(dz), dz, dtau, dkappa

    def step_to_boundary(self, it, ds, dz, dtau, dkappa) -> float:
        _, s, z, tau, kappa = it
        alpha = min(self.cones.max_step(s, ds), self.cones.max_step(z, dz))
        if dtau < 0:
            alpha = min(alpha, -tau / dtau)
        if dkappa < 0:
            alpha = min(alpha, -kappa / dkappa)
        return alpha

    def run(self, verbose: bool):
        """Iterate to a status; returns (status, iterations, x, s, z, tau).

        Where round-off stops the progress (the normal equations square the KKT system's
        conditioning; near the optimum the residuals can grow again), it stops after
        stall_iterations without a better iterate once the best one meets the reduced
        tolerances, and returns that one as optimal_inaccurate (as Clarabel's AlmostSolved
        at InsufficientProgress). At any other stop the best iterate is judged at the
        reduced tolerances."""
        st, q, b, cones = self.st, self.q, self.b, self.cones
        x, s, z, tau, kappa = self.start()
        self.refine = False
        status, k = "max_iterations", 0
        best, best_merit, best_at, best_near = None, np.inf, 0, False
        for k in range(st.max_iter + 1):
            rx = self.times(z, True) + q * tau
            rz = self.times(x) + s - b * tau
            rtau = q @ x + b @ z + kappa
            mu = (s @ z + tau * kappa) / (cones.degree + 1)
            measured = self.measures(x, s, z, tau, rx, rz)
            found = self.check(x, s, z, measured, reduced=False)
            if verbose:
                print(f"{k:3d} pcost {q @ x / tau:+.8e} dcost {-(b @ z) / tau:+.8e} "
                      f"res {_inf(rz) / tau:.1e} {_inf(rx) / tau:.1e} mu {mu:.1e} "
                      f"tau {tau:.1e} kappa {kappa:.1e}")
            if found is not None:
                return found, k, x, s, z, tau
            merit = _distance(measured, st.tol_gap_abs, st.tol_gap_rel, st.tol_feas)
            if merit < best_merit:
                best, best_merit, best_at = (x, s, z, tau), merit, k
                best_near = _distance(measured, st.reduced_tol_gap_abs, st.reduced_tol_gap_rel,
                                      st.reduced_tol_feas) < 1.0
            elif best_near and k - best_at >= st.stall_iterations:
                status = "numerical_error"
                break
            self.refine |= _distance(measured, *(st.refine_below,) * 3) < 1.0
            if k == st.max_iter:
                break
            cones.scaling(s, z)
            lam = cones.lam
            try:
                chol = self.normal.factor(cones.dvals(self.normal),
                                          st.static_regularization)
            except (np.linalg.LinAlgError, sla.LinAlgError):
                status = "numerical_error"
                break
            it = (x, s, z, tau, kappa)
            x1, z1 = self.ksolve(chol, True, -q, b)
            denom = q @ x1 + b @ z1 - kappa / tau
            # predictor (affine scaling)
            lamlam = cones.prod(lam, lam)
            aff = self.direction(chol, it, x1, z1, denom, -rx, -rz, -rtau, -lamlam,
                                 -tau * kappa)
            alpha_aff = min(1.0, self.step_to_boundary(it, *aff[1:]))
            sigma = (1.0 - alpha_aff) ** 3
            # corrector: centring plus Mehrotra's second-order term
            _, ds_a, dz_a, dtau_a, dkappa_a = aff
            cross = cones.prod(cones.apply(ds_a, inverse=True), cones.apply(dz_a))
            d_s = -lamlam - cross + sigma * mu * cones.e
            d_kappa = -tau * kappa - dtau_a * dkappa_a + sigma * mu
            dx, ds, dz, dtau, dkappa = self.direction(
                chol, it, x1, z1, denom, -(1 - sigma) * rx, -(1 - sigma) * rz,
                -(1 - sigma) * rtau, d_s, d_kappa)
            alpha = min(1.0, st.max_step_fraction
                        * self.step_to_boundary(it, ds, dz, dtau, dkappa))
            if not np.isfinite(alpha) or alpha < 1e-10:
                if not self.refine:  # the unrefined step was too inexact: again, refined
                    self.refine = True
                    continue
                status = "numerical_error"
                break
            for _ in range(50):  # back off where round-off put the step on the boundary
                s_new, z_new = s + alpha * ds, z + alpha * dz
                if cones.interior(s_new) and cones.interior(z_new):
                    break
                alpha *= 0.8
            x, s, z = x + alpha * dx, s_new, z_new
            tau, kappa = tau + alpha * dtau, kappa + alpha * dkappa
        if best is not None and best_merit < merit:
            x, s, z, tau = best
        measured = self.measures(x, s, z, tau, self.times(z, True) + q * tau,
                                 self.times(x) + s - b * tau)
        found = self.check(x, s, z, measured, reduced=True)
        if found is not None:
            status = found + "_inaccurate"
        return status, k, x, s, z, tau


def solve_conic(q: np.ndarray, A: sp.spmatrix, b: np.ndarray, n_nonneg: int,
                soc_dims, settings: IpmSettings | None = None, verbose: bool = False,
                **overrides) -> IpmResult:
    """Solve min q^T x s.t. A x + s = b, s in R+^n_nonneg x SOC(soc_dims...).

    A: scipy.sparse (m x n), rows in the cones' order; settings (or keyword overrides of
    IpmSettings' fields): tolerances as Clarabel's. verbose prints each iteration.
    """
    t_start = time.perf_counter()
    st = replace(settings or IpmSettings(), **overrides)
    q = np.asarray(q, dtype=float)
    b = np.asarray(b, dtype=float)
    soc = np.asarray(soc_dims, dtype=np.int64).reshape(-1)
    A = sp.csr_matrix(A, dtype=float)
    A.sort_indices()
    m, n = A.shape
    if q.shape != (n,) or b.shape != (m,) or n_nonneg + int(soc.sum()) != m or np.any(soc < 1):
        raise ValueError(f"solve_conic: A is {m} x {n}, q has {q.shape}, b {b.shape}, cones "
                         f"{n_nonneg} + {soc.tolist()} rows")
    solver = _Solver(q, A, b, n_nonneg, soc, st)
    setup_time = time.perf_counter() - t_start
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        status, iterations, x, s, z, tau = solver.run(verbose)
    solve_time = time.perf_counter() - t_start - setup_time
    objective = np.nan
    if status.startswith("optimal"):
        x, s, z = x / tau, s / tau, z / tau
        objective = float(q @ x)
    elif status.startswith("infeasible"):
        z = z / max(-(b @ z), 1e-300)
        objective = np.inf
    elif status.startswith("unbounded"):
        scale = max(-(q @ x), 1e-300)
        x, s = x / scale, s / scale
        objective = -np.inf
    return IpmResult(status, x, s, z, objective, iterations, solve_time, setup_time)
