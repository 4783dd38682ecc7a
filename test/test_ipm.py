"""The interior-point back end (solve/ipm.py) against Clarabel on the same conic data, and its
certificates and cone algebra checked directly."""

from __future__ import annotations

import numpy as np
import pytest
from ipm_problems import (
    clarabel_solve,
    infeasible,
    planning_problem,
    random_banded,
    reference_grid,
    unbounded,
)

from taxi_planner.solve import ipm, ipm_kernels
from taxi_planner.solve.ipm import solve_conic

PLANNER_TOL = dict(tol_gap_abs=1e-6, tol_gap_rel=1e-6, tol_feas=1e-7)
CLARABEL_STATUS = {"Solved": "optimal", "AlmostSolved": "optimal_inaccurate",
                   "PrimalInfeasible": "infeasible", "DualInfeasible": "unbounded"}


@pytest.fixture(params=["compiled", "numpy"])
def path(request, monkeypatch):
    """Both code paths: the numba kernels (where numba is installed) and the numpy one."""
    if request.param == "compiled":
        if not ipm_kernels.HAVE_NUMBA:
            pytest.skip("numba is not installed (the fast extra)")
    else:
        monkeypatch.setattr(ipm_kernels, "USE_COMPILED", False)
    return request.param


def in_cone(v, n_nonneg, soc_dims, tol):
    """v in R+^n_nonneg x SOC(...), to tol."""
    ok = np.all(v[:n_nonneg] >= -tol)
    start = n_nonneg
    for k in soc_dims:
        ok &= v[start] >= np.linalg.norm(v[start + 1:start + k]) - tol
        start += k
    return bool(ok)


def assert_optimal_like_clarabel(p, result, rel=1e-6):
    ref = clarabel_solve(p, **PLANNER_TOL)
    assert CLARABEL_STATUS[str(ref.status)] == "optimal"
    assert result.status == "optimal"
    assert result.objective == pytest.approx(ref.obj_val, rel=rel, abs=rel)
    # the answer checked on its own: primal and dual feasible, zero gap
    x, s, z = result.x, result.s, result.z
    scale = 1 + np.abs(p.b).max()
    assert np.abs(p.A @ x + s - p.b).max() < 1e-6 * scale
    assert np.abs(p.A.T @ z + p.q).max() < 1e-6 * (1 + np.abs(p.q).max())
    assert in_cone(s, p.n_nonneg, p.soc_dims, 1e-9) and in_cone(z, p.n_nonneg, p.soc_dims, 1e-9)
    assert p.q @ x + p.b @ z == pytest.approx(0, abs=1e-6 * (1 + abs(ref.obj_val)))
    return ref


@pytest.mark.parametrize("n,rows,socs,seed,dense", [
    (30, 20, [], 0, 0), (80, 60, [], 1, 0), (200, 150, [], 2, 0),
    (40, 20, [3] * 10, 3, 0), (120, 60, [3, 4, 5] * 10, 4, 0),
    (300, 100, [3] * 80 + [6] * 5, 5, 0),
    (300, 100, [3] * 80, 6, 2),  # two budget rows over every variable: the low-rank term
])
def test_random_banded_problems_match_clarabel(path, n, rows, socs, seed, dense):
    p = random_banded(n, rows, socs, seed, dense=dense)
    assert_optimal_like_clarabel(p, solve_conic(*p.args, **PLANNER_TOL))
    normal = ipm._Normal.of(ipm.sp.csr_matrix(p.A), p.n_nonneg, np.array(p.soc_dims))
    assert normal.dense.size == dense and normal.bandwidth < 60


@pytest.mark.parametrize("seed", [0, 1])
def test_infeasible_problem_gives_a_certificate(path, seed):
    p = infeasible(random_banded(50, 30, [3] * 10, seed))
    result = solve_conic(*p.args, **PLANNER_TOL)
    assert CLARABEL_STATUS[str(clarabel_solve(p, **PLANNER_TOL).status)] == "infeasible"
    assert result.status == "infeasible"
    z = result.z  # b^T z = -1, A^T z = 0, z in K*: no x can satisfy A x + s = b
    assert p.b @ z == pytest.approx(-1.0)
    assert np.abs(p.A.T @ z).max() < 1e-6
    assert in_cone(z, p.n_nonneg, p.soc_dims, 1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_unbounded_problem_gives_a_certificate(path, seed):
    p = unbounded(random_banded(50, 30, [3] * 10, seed))
    result = solve_conic(*p.args, **PLANNER_TOL)
    assert CLARABEL_STATUS[str(clarabel_solve(p, **PLANNER_TOL).status)] == "unbounded"
    assert result.status == "unbounded"
    x, s = result.x, result.s  # q^T x = -1, A x + s = 0, s in K: a ray of descent
    assert p.q @ x == pytest.approx(-1.0)
    assert np.abs(p.A @ x + s).max() < 1e-6
    assert in_cone(s, p.n_nonneg, p.soc_dims, 1e-9)


@pytest.mark.parametrize("epsilon", [1.0, 0.5])
def test_planning_problem_matches_clarabel(path, epsilon):
    """The paper's model on the reference route's grid (ds doubled to keep the test fast):
    the same optimum, and the same speed profile (unique for the time-optimal case)."""
    grid = reference_grid(2.0)
    p = planning_problem(grid, epsilon=epsilon)
    result = solve_conic(*p.args, **PLANNER_TOL)
    ref = assert_optimal_like_clarabel(p, result)
    n = grid.n_points
    if epsilon == 1.0:
        assert np.abs(result.x[:n] - np.asarray(ref.x)[:n]).max() < 1e-3


def test_status_limits_and_bad_input():
    p = random_banded(40, 20, [3] * 5, 7)
    assert solve_conic(*p.args, max_iter=2).status == "max_iterations"
    with pytest.raises(ValueError, match="cones"):
        solve_conic(p.q, p.A, p.b, p.n_nonneg + 1, p.soc_dims)


def test_stalled_progress_returns_the_best_iterate():
    """Tolerances the normal equations cannot reach (their conditioning is the KKT system's
    squared): once the best iterate meets the reduced tolerances and round-off stops the
    progress, that iterate comes back as optimal_inaccurate after stall_iterations (before,
    200 iterations to max_iterations, whose last iterate had drifted off)."""
    p = planning_problem(reference_grid(4.0))
    ref = clarabel_solve(p)
    result = solve_conic(*p.args, tol_gap_abs=1e-14, tol_gap_rel=1e-14, tol_feas=1e-14)
    assert result.status == "optimal_inaccurate"
    assert result.iterations < 60
    assert result.objective == pytest.approx(ref.obj_val, rel=1e-8)


def _cone_pair(rng, n_nonneg, dims):
    parts_s, parts_z = [rng.uniform(0.1, 2, n_nonneg)], [rng.uniform(0.1, 2, n_nonneg)]
    for k in dims:
        for parts in (parts_s, parts_z):
            u = rng.normal(size=k - 1)
            parts.append(np.r_[1.0 + rng.uniform(), rng.uniform(0.1, 0.99) * u / np.linalg.norm(u)])
    return np.concatenate(parts_s), np.concatenate(parts_z)


def test_nesterov_todd_scaling_and_jordan_algebra(path):
    """W^2 z = s (so W z = W^-1 s = lambda), W^-2 from its entries equals W^-1 W^-1,
    lambda o (lambda \\ r) = r, and the step to the boundary lands on it."""
    rng = np.random.default_rng(3)
    nn, dims = 4, np.array([3, 4, 2, 5])
    s, z = _cone_pair(rng, nn, dims)
    m = s.size
    A = np.eye(m)
    normal = ipm._Normal(ipm.sp.csr_matrix(A), nn, dims)
    cones = (ipm._CompiledCones(m, nn, dims, normal.ndval) if path == "compiled"
             else ipm._Cones(m, nn, dims))
    cones.scaling(s, z)
    np.testing.assert_allclose(cones.w2(z), s, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cones.apply(z), cones.apply(s, inverse=True), atol=1e-12)
    np.testing.assert_allclose(cones.lam, cones.apply(z), atol=1e-14)
    v = rng.normal(size=m)
    winv2 = np.zeros((m, m))
    dv = cones.dvals(normal)
    winv2[np.arange(nn), np.arange(nn)] = dv[:nn]
    winv2[normal.tri_a, normal.tri_b] = dv[nn:]
    winv2[normal.tri_b, normal.tri_a] = dv[nn:]
    np.testing.assert_allclose(winv2 @ v, cones.winv2(v), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(cones.prod(cones.lam, cones.div(cones.lam, v)), v, atol=1e-10)
    d = rng.normal(size=m)
    alpha = cones.max_step(s, d)
    edge = s + alpha * d
    assert in_cone(edge, nn, dims, 1e-9) and not cones.interior(s + 1.001 * alpha * d)
