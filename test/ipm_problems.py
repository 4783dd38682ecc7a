"""Conic test problems for the interior-point back end (test_ipm.py, benchmarks/bench_ipm.py),
in its form min q^T x s.t. A x + s = b, s in R+^n_nonneg x SOC(soc_dims...), and Clarabel
called directly on the same data as the reference.

The planning-like problem is the paper's model written again (test/paper_model.py, not
taxi_planner.model): b = v^2 at the nodes, the efforts eqs. (23)-(25) affine in the
interval's (a, b), eq. (11) torque and nose-gear bounds, the power line (28) at both ends of
each interval, eq. (34) speed limits, and the time (30) through the epigraphs c^2 <= b and
d (c_i + c_i+1) >= 1 as rotated cones; optionally the fuel (32) through T^+ >= T.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import paper_model
import scipy.sparse as sp

from taxi_planner.params import Params, Planner
from taxi_planner.route.geometry import SmoothPath, build_grid
from taxi_planner.route.reference import ReferenceRoute


@dataclass(frozen=True)
class Conic:
    q: np.ndarray
    A: sp.csc_matrix
    b: np.ndarray
    n_nonneg: int
    soc_dims: list[int]

    @property
    def args(self):
        return self.q, self.A, self.b, self.n_nonneg, self.soc_dims


def clarabel_solve(p: Conic, **settings):
    """Clarabel's solution of the same problem (its DefaultSolver, P = 0)."""
    cones = [clarabel.NonnegativeConeT(p.n_nonneg)] + [clarabel.SecondOrderConeT(k)
                                                      for k in p.soc_dims]
    st = clarabel.DefaultSettings()
    st.verbose = False
    for k, v in settings.items():
        setattr(st, k, v)
    n = p.A.shape[1]
    return clarabel.DefaultSolver(sp.csc_matrix((n, n)), p.q, p.A, p.b, cones, st).solve()


def _interior(rng, n_nonneg: int, soc_dims) -> np.ndarray:
    parts = [rng.uniform(0.1, 1.0, n_nonneg)]
    for k in soc_dims:
        u = rng.normal(size=k - 1)
        parts.append(np.r_[1.0, 0.9 * rng.uniform() * u / max(np.linalg.norm(u), 1e-12)])
    return np.concatenate(parts)


def random_banded(n: int, n_rows: int, soc_dims, seed: int, width: int = 3,
                  dense: int = 0) -> Conic:
    """A random problem whose rows couple variables within `width` of each other, feasible
    and bounded by construction: a box on every variable, b = A x0 + s0 and q = -A^T z0 with
    s0, z0 in the cone's interior. dense: that many rows over every variable (as a budget
    over the whole route) among the nonnegative ones."""
    rng = np.random.default_rng(seed)
    soc_dims = list(soc_dims)
    centres = np.concatenate([rng.integers(0, n, n_rows)]
                             + [np.full(k, rng.integers(0, n)) for k in soc_dims])
    rows, cols = [], []
    for i, c in enumerate(centres):
        js = np.unique(np.clip(c + rng.integers(-width, width + 1, 3), 0, n - 1))
        rows += [i] * js.size
        cols += js.tolist()
    body = sp.csr_matrix((rng.normal(size=len(rows)), (rows, cols)),
                         shape=(centres.size, n))
    budgets = sp.csr_matrix(rng.uniform(0.5, 1.5, (dense, n)))
    A = sp.vstack([sp.eye(n), -sp.eye(n), budgets, body]).tocsc()
    n_nonneg = 2 * n + dense + n_rows
    x0 = rng.normal(size=n)
    s0, z0 = _interior(rng, n_nonneg, soc_dims), _interior(rng, n_nonneg, soc_dims)
    # a third of the nonnegative rows active at (x0, s0): a degenerate-free vertex is rare
    active = rng.uniform(size=n_nonneg) < 0.3
    s0[:n_nonneg][active] = 0.0
    z0[:n_nonneg][~active & (rng.uniform(size=n_nonneg) < 0.5)] = 0.0
    return Conic(-(A.T @ z0), A, A @ x0 + s0, n_nonneg, soc_dims)


def infeasible(p: Conic) -> Conic:
    """p with x_0 >= 5 and x_0 <= 4 added (its box keeps it feasible otherwise)."""
    n = p.A.shape[1]
    rows = sp.csr_matrix(([-1.0, 1.0], ([0, 1], [0, 0])), shape=(2, n))
    return Conic(p.q, sp.vstack([rows, p.A]).tocsc(), np.r_[-5.0, 4.0, p.b], p.n_nonneg + 2,
                 p.soc_dims)


def unbounded(p: Conic) -> Conic:
    """p of random_banded without its box, and a cost direction with A d <= 0, q^T d < 0: dual
    infeasible."""
    n = p.A.shape[1]
    body = p.A[2 * n:]
    d = np.zeros(n)
    free = np.flatnonzero(np.asarray(abs(body).sum(axis=0)).ravel() == 0)
    d[free[0] if free.size else 0] = 1.0
    q = p.q.copy()
    if free.size:
        q[free[0]] = -1.0
        return Conic(q, body.tocsc(), p.b[2 * n:], p.n_nonneg - 2 * n, p.soc_dims)
    # every variable used: open the problem along x_0 with a column of its own
    extra = sp.csc_matrix((body.shape[0], 1))
    return Conic(np.r_[q, -1.0], sp.hstack([body, extra]).tocsc(), p.b[2 * n:],
                 p.n_nonneg - 2 * n, p.soc_dims)


def reference_grid(ds_scale: float = 1.0, tiles: int = 1):
    """The planner's grid of the reference route, ds_straight and ds_curve times ds_scale;
    tiles > 1: its pattern of straights and turns that many times (as bench_plan.py)."""
    pl = Planner()
    pl = Planner(ds_straight=pl.ds_straight * ds_scale, ds_curve=pl.ds_curve * ds_scale)
    ref = ReferenceRoute()
    if tiles > 1:
        ref = ReferenceRoute(straights=ref.straights + ref.straights[1:] * (tiles - 1),
                             radii=ref.radii * tiles, angles_deg=ref.angles_deg * tiles)
    return build_grid(SmoothPath(*ref.points()), pl)


class _Rows:
    """Rows of A x + s = b collected block by block (nonnegative first, cones after)."""

    def __init__(self, n: int):
        self.n, self.r, self.c, self.v, self.b, self.m = n, [], [], [], [], 0

    def add(self, entries, rhs):
        """entries: list of (column index array, value array) per row block of len(rhs)."""
        rhs = np.asarray(rhs, float)
        k = np.arange(rhs.size) + self.m
        for cols, vals in entries:
            self.r.append(k)
            self.c.append(np.broadcast_to(cols, k.shape))
            self.v.append(np.broadcast_to(vals, k.shape).astype(float))
        self.b.append(rhs)
        self.m += rhs.size

    def add_cones(self, dim: int, entries, rhs):
        """Cones of dimension dim, one per element of the column arrays; entries: (row in
        the cone, column array, value array); rhs: the dim right-hand sides of every cone."""
        count = entries[0][1].size
        base = self.m + dim * np.arange(count)
        for r, cols, vals in entries:
            self.r.append(base + r)
            self.c.append(cols)
            self.v.append(np.asarray(vals, float))
        self.b.append(np.tile(np.asarray(rhs, float), count))
        self.m += dim * count

    def matrix(self):
        A = sp.csc_matrix((np.concatenate(self.v), (np.concatenate(self.r),
                                                   np.concatenate(self.c))),
                          shape=(self.m, self.n))
        return A, np.concatenate(self.b)


def planning_problem(grid, params: Params | None = None, epsilon: float = 1.0) -> Conic:
    """The paper's model on grid, scaled to order 1 (model notes 6); see the module doc."""
    params = params or Params()
    ac, mo, apu, pl = params.aircraft, params.motor, params.apu, params.planner
    n, m = grid.n_points, grid.n_points - 1
    ds, s = grid.ds, grid.s
    v_ref = float(grid.speed_limit.max())
    b_ref = v_ref**2
    kappa_mid = 0.5 * (grid.curvature[:-1] + grid.curvature[1:])
    rate_mid = 0.5 * (grid.curvature_rate[:-1] + grid.curvature_rate[1:])
    eff = paper_model.efforts(kappa_mid, rate_mid, params)
    fuel = epsilon < 1
    ib, ic, idd = np.arange(n), n + np.arange(n), 2 * n + np.arange(m)
    ipos = 2 * n + m + np.arange(2 * m) if fuel else None
    nvar = 2 * n + m + (2 * m if fuel else 0)
    k = np.arange(m)
    lo, hi = ib[k], ib[k + 1]
    rows = _Rows(nvar)
    # eq. (34), the boundary speeds as upper bounds, and b >= 0
    upper = grid.speed_limit**2 / b_ref
    upper[0], upper[-1] = pl.start_speed**2 / b_ref, pl.end_speed**2 / b_ref
    rows.add([(ib, 1.0)], upper)
    rows.add([(ib, -1.0)], np.zeros(n))
    bounds = (mo.torque_max, mo.torque_max, ac.nose_force_max)
    for col, bound in enumerate(bounds):
        # effort = P a + Q b_mid + W with a = b_ref (b_i+1 - b_i) / (2 ds), eq. (18)
        ga = b_ref * eff.P[:, col] / (2 * ds) / bound
        gb = 0.5 * b_ref * eff.Q[:, col] / bound
        w = eff.W[:, col] / bound
        e_lo, e_hi = gb - ga, gb + ga  # coefficients of b_i, b_i+1
        for sign in (1.0, -1.0):  # eq. (11): |effort| <= bound
            rows.add([(lo, sign * e_lo), (hi, sign * e_hi)], 1.0 - sign * w)
            if col < 2:  # eq. (28) at both ends: |T| + k_P b_end <= T_max + k_P b_P
                kp = mo.power_slope * b_ref / bound
                for end in (lo, hi):
                    cl = sign * e_lo + (kp if end is lo else 0.0)
                    ch = sign * e_hi + (kp if end is hi else 0.0)
                    rows.add([(lo, cl), (hi, ch)],
                             1.0 - sign * w + mo.power_slope * mo.power_knee / bound)
        if fuel and col < 2:  # T+ >= T and T+ >= 0
            rows.add([(lo, e_lo), (hi, e_hi), (ipos[col * m + k], -1.0)], -w)
            rows.add([(ipos[col * m + k], -1.0)], np.zeros(m))
    n_nonneg = rows.m
    # c^2 <= b as ||(2 c, b - 1)|| <= b + 1; d (c_i + c_i+1) >= 1 as
    # ||(2, d - c_i - c_i+1)|| <= d + c_i + c_i+1, each cone's rows together
    one, ones = np.ones(n), np.ones(m)
    rows.add_cones(3, [(0, ib, -one), (1, ic, -2 * one), (2, ib, -one)], [1.0, 0.0, -1.0])
    rows.add_cones(3, [(0, idd, -ones), (0, ic[:-1], -ones), (0, ic[1:], -ones),
                       (2, idd, -ones), (2, ic[:-1], ones), (2, ic[1:], ones)],
                   [0.0, 2.0, 0.0])
    A, b = rows.matrix()
    A.eliminate_zeros()
    # objective eps * T + (1 - eps) * fuel, eq. (33), over the time of the route at v_ref
    t_nominal = float(s[-1] / v_ref)
    scale = (epsilon + (1 - epsilon) * apu.idle_fuel_flow) * t_nominal
    q = np.zeros(nvar)
    q[idd] = (epsilon + (1 - epsilon) * apu.idle_fuel_flow) * 2 * ds / v_ref / scale
    if fuel:
        drive = (1 - epsilon) * apu.fuel_per_watt * mo.torque_max / ac.wheel_radius
        q[ipos] = np.tile(drive * ds, 2) / scale
    return Conic(q, A, b, n_nonneg, [3] * (n + m))
