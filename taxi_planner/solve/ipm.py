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
    static_regularization: float = 1e-9  # delta on the normal matrix's diagonal
    refine_steps: int = 4
    refine_rel_tol: float = 1e-13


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


class _Normal:
    """The pattern of A^T D A for a block-diagonal D (1 x 1 per nonnegative row, k x k per
    cone) in a bandwidth-reducing order, and the map from (D entry, A nonzero pair) to the
    envelope slots, so that each assembly is one pass."""

    def __init__(self, A: sp.csr_matrix, n_nonneg: int, soc_dims: np.ndarray):
        n, m = A.shape[1], A.shape[0]
        row = np.repeat(np.arange(m), np.diff(A.indptr))
        col, val = A.indices, A.data
        # block of each row: the nonnegative rows one each, then one per cone
        cone_of = np.repeat(np.arange(soc_dims.size), soc_dims)
        block = np.concatenate([np.arange(n_nonneg), n_nonneg + cone_of])
        blk = block[row]
        nblk = n_nonneg + soc_dims.size
        cnt = np.bincount(blk, minlength=nblk)
        bstart = np.concatenate([[0], np.cumsum(cnt)[:-1]])
        reps = cnt[blk]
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
        self.coef = np.bincount(self.inverse, weights=val[e1] * val[e2], minlength=key.size)
        self.perm, self.pos = perm, pos
        self.first, self.ptr = first.astype(np.int64), ptr.astype(np.int64)
        self.nval = int(ptr[-1])
        self.diag = ptr[1:] - 1
        entry_row = np.repeat(np.arange(n), length)
        entry_col = np.arange(self.nval) - np.repeat(ptr[:-1], length) + np.repeat(first, length)
        self.band_index = (entry_row - entry_col, entry_col)
        self.bandwidth = int((length - 1).max()) if n else 0
        # the D entries of the cones' upper triangles: rows a, b and their cone
        ca = [np.repeat(np.arange(kk), np.arange(kk, 0, -1)) for kk in soc_dims]
        cb = [np.concatenate([np.arange(a, kk) for a in range(kk)]) for kk in soc_dims]
        self.tri_cone = np.repeat(np.arange(soc_dims.size), tri)
        self.tri_a = (np.concatenate(ca) if ca else np.zeros(0, int)) + soc_start[self.tri_cone]
        self.tri_b = (np.concatenate(cb) if cb else np.zeros(0, int)) + soc_start[self.tri_cone]
        self.tri_j = np.where(self.tri_a == self.tri_b,
                              np.where(self.tri_a == soc_start[self.tri_cone], 1.0, -1.0), 0.0)

    def factor(self, dvals: np.ndarray, delta: float) -> EnvelopeCholesky:
        val = assemble(self.nval, self.slot, self.didx, self.coef, dvals)
        val[self.diag] += delta
        return EnvelopeCholesky(val, self.ptr, self.first, self.band_index, self.bandwidth)

    def solve(self, chol: EnvelopeCholesky, r: np.ndarray) -> np.ndarray:
        out = np.empty_like(r)
        out[self.perm] = chol.solve(r[self.perm])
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

    def dvals(self, tri_cone, tri_a, tri_b, tri_j) -> np.ndarray:
        """The entries of W^-2: the nonnegative rows' diagonal, then each cone's upper
        triangle of (2 u u^T - J) / eta^2 with u = J wbar."""
        parts = [1.0 / self.w_nn**2]
        if self.dims.size:
            u = np.where(self.head, self.wbar, -self.wbar)
            nn = self.nn
            ua, ub = u[tri_a - nn], u[tri_b - nn]
            parts.append((2.0 * ua * ub - tri_j) / self.eta[tri_cone] ** 2)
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


def _inf(v: np.ndarray) -> float:
    return float(np.max(np.abs(v))) if v.size else 0.0


def solve_conic(q: np.ndarray, A: sp.spmatrix, b: np.ndarray, n_nonneg: int,
                soc_dims, settings: IpmSettings | None = None, **overrides) -> IpmResult:
    """Solve min q^T x s.t. A x + s = b, s in R+^n_nonneg x SOC(soc_dims...).

    settings (or keyword overrides of IpmSettings' fields): tolerances as Clarabel's.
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
    At = A.T.tocsr()
    normal = _Normal(A, n_nonneg, soc)
    cones = _Cones(m, n_nonneg, soc)
    setup_time = time.perf_counter() - t_start
    delta = st.static_regularization

    def ksolve(chol, r1, r2, w2, winv2):
        """[[0, A^T], [A, -W^2]] [dx; dz] = [r1; r2] by the normal equations, refined."""
        dx = normal.solve(chol, r1 + At @ winv2(r2))
        dz = winv2(A @ dx - r2)
        scale = max(_inf(r1), _inf(r2), 1e-300)
        for _ in range(st.refine_steps):
            e1 = r1 - At @ dz
            e2 = r2 - (A @ dx - w2(dz))
            if max(_inf(e1), _inf(e2)) <= st.refine_rel_tol * scale:
                break
            cx = normal.solve(chol, e1 + At @ winv2(e2))
            dx += cx
            dz += winv2(A @ cx - e2)
        return dx, dz

    def identity(v):
        return v

    # the start: least-squares x and least-norm z (W = I), moved into the cone
    chol = normal.factor(np.concatenate([np.ones(n_nonneg), cones_identity_dvals(normal, soc)]),
                         delta)
    x, z0 = ksolve(chol, np.zeros(n), b, identity, identity)
    s = cones.shift(-z0)
    _, z = ksolve(chol, -q, np.zeros(m), identity, identity)
    z = cones.shift(z)
    tau = kappa = 1.0
    norm_q, norm_b = _inf(q), _inf(b)
    status, it = "max_iterations", 0

    def check(x, s, z, tau, kappa, rx, rz, reduced):
        """Clarabel's termination tests on the current iterate; a status or None."""
        tol = (st.reduced_tol_gap_abs, st.reduced_tol_gap_rel, st.reduced_tol_feas,
               st.reduced_tol_infeas_abs, st.reduced_tol_infeas_rel) if reduced else (
            st.tol_gap_abs, st.tol_gap_rel, st.tol_feas, st.tol_infeas_abs, st.tol_infeas_rel)
        gap_abs_tol, gap_rel_tol, feas_tol, inf_abs, inf_rel = tol
        xs, ss, zs = x / tau, s / tau, z / tau
        pcost, dcost = q @ xs, -(b @ zs)
        gap_abs = abs(pcost - dcost)
        gap_rel = gap_abs / max(1.0, min(abs(pcost), abs(dcost)))
        res_p = _inf(rz) / tau / max(1.0, norm_b + _inf(xs) + _inf(ss))
        res_d = _inf(rx) / tau / max(1.0, norm_q + _inf(xs) + _inf(zs))
        if (gap_abs < gap_abs_tol or gap_rel < gap_rel_tol) and res_p < feas_tol \
                and res_d < feas_tol:
            return "optimal"
        bz, qx = b @ z, q @ x
        if bz < 0 and -bz > inf_abs * max(1.0, _inf(z)) and \
                _inf(At @ z) < -inf_rel * bz:
            return "infeasible"
        if qx < 0 and -qx > inf_abs * max(1.0, _inf(x)) and \
                _inf(A @ x + s) < -inf_rel * qx:
            return "unbounded"
        return None

    for it in range(st.max_iter + 1):
        rx = At @ z + q * tau
        rz = A @ x + s - b * tau
        rtau = q @ x + b @ z + kappa
        mu = (s @ z + tau * kappa) / (cones.degree + 1)
        found = check(x, s, z, tau, kappa, rx, rz, reduced=False)
        if found is not None:
            status = found
            break
        if it == st.max_iter:
            break
        cones.scaling(s, z)
        lam = cones.lam
        try:
            dv = cones.dvals(normal.tri_cone, normal.tri_a, normal.tri_b, normal.tri_j)
            chol = normal.factor(dv, delta)
        except (np.linalg.LinAlgError, sla.LinAlgError, FloatingPointError):
            status = "numerical_error"
            break
        w2, winv2 = cones.w2, cones.winv2
        x1, z1 = ksolve(chol, -q, b, w2, winv2)
        denom = q @ x1 + b @ z1 - kappa / tau

        def direction(d_x, d_z, d_tau, d_s, d_kappa):
            ws = cones.apply(cones.div(lam, d_s))  # W (lambda \ d_s)
            x2, z2 = ksolve(chol, d_x, d_z - ws, w2, winv2)  # noqa: B023
            dtau = (d_tau - d_kappa / tau - q @ x2 - b @ z2) / denom  # noqa: B023
            dx, dz = x2 + dtau * x1, z2 + dtau * z1  # noqa: B023
            ds = ws - w2(dz)  # noqa: B023
            dkappa = (d_kappa - kappa * dtau) / tau
            return dx, ds, dz, dtau, dkappa

        def step_to_boundary(ds, dz, dtau, dkappa):
            alpha = min(cones.max_step(s, ds), cones.max_step(z, dz))  # noqa: B023
            if dtau < 0:
                alpha = min(alpha, -tau / dtau)
            if dkappa < 0:
                alpha = min(alpha, -kappa / dkappa)
            return alpha

        # predictor (affine scaling)
        lamlam = cones.prod(lam, lam)
        aff = direction(-rx, -rz, -rtau, -lamlam, -tau * kappa)
        alpha_aff = min(1.0, step_to_boundary(*aff[1:]))
        sigma = (1.0 - alpha_aff) ** 3
        # corrector: centring plus Mehrotra's second-order term
        _, ds_a, dz_a, dtau_a, dkappa_a = aff
        cross = cones.prod(cones.apply(ds_a, inverse=True), cones.apply(dz_a))
        d_s = -lamlam - cross + sigma * mu * cones.e
        d_kappa = -tau * kappa - dtau_a * dkappa_a + sigma * mu
        dx, ds, dz, dtau, dkappa = direction(-(1 - sigma) * rx, -(1 - sigma) * rz,
                                             -(1 - sigma) * rtau, d_s, d_kappa)
        alpha = min(1.0, st.max_step_fraction * step_to_boundary(ds, dz, dtau, dkappa))
        if not np.isfinite(alpha) or alpha < 1e-10:
            status = "numerical_error"
            break
        x, s, z = x + alpha * dx, s + alpha * ds, z + alpha * dz
        tau, kappa = tau + alpha * dtau, kappa + alpha * dkappa
    if status in ("max_iterations", "numerical_error"):
        rx = At @ z + q * tau
        rz = A @ x + s - b * tau
        found = check(x, s, z, tau, kappa, rx, rz, reduced=True)
        if found is not None:
            status = found + "_inaccurate"
    solve_time = time.perf_counter() - t_start - setup_time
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
    else:
        objective = np.nan
    return IpmResult(status, x, s, z, objective, it, solve_time, setup_time)


def cones_identity_dvals(normal: _Normal, soc: np.ndarray) -> np.ndarray:
    """The cones' upper-triangle entries of the identity (W = I)."""
    return (normal.tri_a == normal.tri_b).astype(float)
