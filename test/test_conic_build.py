"""The direct conic build of eq. (33) (solve/conic.py, solve/affine.py) by values: the affine
helper against dense numpy, the problem's declared form, the readout of a solve, and plans
whose optimum is known from outside the planner where the short-route tests leave a row
inactive (the speed limit, eq. 34) or a weight unused (a mixed epsilon). Fast enough for
`make mutation` (docs/mutation.md), part of `make test`.
"""

import dataclasses
import time

import cvxpy_reference
import numpy as np
import paper_model
import pytest
import scipy.sparse as sp
from conftest import PAPER
from ipopt_oracle import ipopt_plan
from toppra_oracle import toppra_time

from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.plan import sequential as plan_sequential
from taxi_planner.route.load import RouteInput
from taxi_planner.route.reference import ReferenceRoute
from taxi_planner.route.schedule import StartState
from taxi_planner.solve import clarabel_backend, conic
from taxi_planner.solve.affine import Affine

LINE = PAPER.replace("planner", power_model="line")
CORNER = ReferenceRoute(straights=(300.0, 350.0), radii=(300.0,), angles_deg=(90.0,))
HEAT = 3.5e9  # N^2 m^2 s per motor, binds on CORNER
WIDTH = 7


def dense(expr: Affine) -> tuple[np.ndarray, np.ndarray]:
    """(coefficient matrix, constant) of an expression, from its triplets."""
    return expr.matrix(WIDTH).toarray(), expr.const


@pytest.fixture
def pair():
    """Two expressions in x (7 entries): 5 rows each, the last rows of y without
    coefficients (a trailing constant block)."""
    x = Affine.variable(1, 5)  # x[1:6]
    y = Affine.variable(0, 3) * np.array([2.0, -1.0, 0.5])
    y = Affine(y.row, y.col, y.val, y.const + np.array([1.0, 2.0, 3.0]))
    y = y + Affine.constant(np.zeros(3))
    y = Affine(y.row, y.col, y.val, np.concatenate([y.const, [4.0, 5.0]]))  # rows 3, 4: const
    return x, y


def test_affine_rows_and_values(pair):
    x, y = pair
    mx, cx = dense(x)
    my, cy = dense(y)
    assert my.shape == (5, WIDTH)  # the trailing constant rows keep their place
    np.testing.assert_array_equal(my[3:], 0.0)
    point = np.arange(1.0, WIDTH + 1) ** 1.5
    np.testing.assert_allclose(y.value(point), my @ point + cy)
    w = np.array([1.0, -2.0, 3.0, 0.5, 4.0])
    for expr, (m, c) in (
            (x + y, (mx + my, cx + cy)), (x - y, (mx - my, cx - cy)), (2.5 - y, (-my, 2.5 - cy)),
            (-x, (-mx, -cx)), (y * 3.0, (3 * my, 3 * cy)), (w * y, (w[:, None] * my, w * cy)),
            (y / w, (my / w[:, None], cy / w)), (x + 1, (mx, cx + 1)),
            (x.diff(), (np.diff(mx, axis=0), np.diff(cx)))):
        got_m, got_c = dense(expr)
        np.testing.assert_allclose(got_m, m, atol=1e-15)
        np.testing.assert_allclose(got_c, c, atol=1e-15)
        np.testing.assert_allclose(expr.value(point), m @ point + c, atol=1e-12)
    # the weighted sum and the total, one row
    np.testing.assert_allclose(dense(y.dot(w))[0], [w @ my])
    np.testing.assert_allclose(y.dot(w).const, [w @ cy])
    np.testing.assert_allclose(dense(y.total())[0], my.sum(axis=0, keepdims=True))


@pytest.mark.parametrize("index", [slice(1, 4), slice(1, None, 2), slice(3, 0, -1),
                                   slice(None, None, -2), np.array([4, 0, 0, 2])])
def test_affine_selection(pair, index):
    x, y = pair
    for expr in (x, y, x - 2 * y):
        m, c = dense(expr)
        got_m, got_c = dense(expr[index])
        np.testing.assert_array_equal(got_m, m[index])
        np.testing.assert_array_equal(got_c, c[index])


def test_affine_matrix_map_and_compact(pair):
    x, y = pair
    d = sp.random(4, 5, density=0.6, random_state=3, format="csr")
    for expr in (x, y, x + y + y, Affine.constant(np.arange(5.0))):
        m, c = dense(expr)
        mapped = d @ expr
        np.testing.assert_allclose(dense(mapped)[0], d @ m, atol=1e-15)
        np.testing.assert_allclose(mapped.const, d @ c)
        merged = expr.compact()
        np.testing.assert_allclose(dense(merged)[0], m)
        pairs = np.stack([merged.row, merged.col], axis=1)
        assert len(np.unique(pairs, axis=0)) == len(pairs)  # each (row, col) once


@pytest.fixture(scope="module")
def corner_solve():
    """The first solve of the default model (free sideslip, elastic) on a 300 m radius
    corner with a binding heat budget, as plan_route poses it."""
    calls = []
    real = plan_sequential.solve

    def recording(request):
        calls.append(request)
        return real(request)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plan_sequential, "solve", recording)
        plan_route(RouteInput(*CORNER.points(), "corner"),
                   Params().replace("planner", epsilon=0.0, heat_limit=HEAT))
    return calls[0]


def test_problem_has_the_declared_form(corner_solve):
    """The layout's slices tile x in order, A has one row per cone entry."""
    problem, _ = conic.build(corner_solve)
    rows, width = problem.A.shape
    assert rows == problem.n_nonneg + sum(problem.soc_dims) == problem.b.size
    assert width == problem.q.size
    start = 0
    for where in problem.layout.values():
        assert where.start == start and where.stop > where.start
        start = where.stop
    assert start == width


def test_a_repeated_pattern_of_one_grid_reuses_the_solver(corner_solve, monkeypatch):
    """Clarabel is set up once per pattern of one grid (the sequential loop's repeats) and
    updated with the values after that, to the same optimum; another grid object, or
    another pattern, gets a solver of its own, and its answer does not depend on the kept one."""
    made = []
    real = clarabel_backend.clarabel.DefaultSolver

    def counting(*a):
        made.append(a[1].size)
        return real(*a)

    monkeypatch.setattr(clarabel_backend.clarabel, "DefaultSolver", counting)
    monkeypatch.setattr(clarabel_backend, "_REUSE", clarabel_backend._Reuse())
    first = clarabel_backend.solve(corner_solve)
    again = clarabel_backend.solve(corner_solve)
    assert len(made) == 1
    assert again.status == first.status == "optimal"
    assert again.objective == pytest.approx(first.objective, rel=1e-6)
    np.testing.assert_allclose(again.b, first.b, rtol=1e-4, atol=1e-4)
    other_grid = dataclasses.replace(corner_solve.grid)
    other = clarabel_backend.solve(dataclasses.replace(corner_solve, grid=other_grid))
    assert len(made) == 2 and other.objective == first.objective  # a fresh solve, the same
    no_budget = clarabel_backend.solve(dataclasses.replace(corner_solve, grid=other_grid,
                                                           heat_limit=None))
    assert len(made) == 3 and no_budget.objective < first.objective  # a pattern of its own
    kept = clarabel_backend._REUSE
    del other_grid
    assert kept._solver is None  # the grid gone, the solver is not kept for it


def test_readout_of_a_solve(corner_solve):
    """The Solution's heats and drive fuel are eqs. (29) and (32) of its own arrays; an
    optimal_inaccurate answer is read out as an optimal one; the build time is a time."""
    grid, params = corner_solve.grid, corner_solve.params
    epsilon, heat_limit = corner_solve.epsilon, corner_solve.heat_limit
    answer = {}

    def inaccurate(problem):
        status, x, spent = clarabel_backend.solve_conic(problem)
        answer.update(status=status, x=x)
        return "optimal_inaccurate", x, spent

    t0 = time.perf_counter()
    sol = conic.solve_with(inaccurate, corner_solve)
    wall = time.perf_counter() - t0
    assert answer["status"] == "optimal" and sol.status == "optimal_inaccurate"
    assert 0 < sol.setup_time < wall
    exact = clarabel_backend.solve(corner_solve)
    assert sol.objective == exact.objective
    dt = paper_model.interval_times(grid.s, np.maximum(sol.b, 0.0))
    ac, apu = params.aircraft, params.apu
    assert sol.heat == pytest.approx((np.sum(dt * sol.torque_l**2),
                                      np.sum(dt * sol.torque_r**2)), rel=1e-5)
    assert max(sol.heat) == pytest.approx(heat_limit, rel=1e-5)  # binds
    pw = np.maximum(sol.torque_l, 0) + np.maximum(sol.torque_r, 0)
    drive = apu.fuel_per_watt / ac.wheel_radius * np.sum(grid.ds * pw)
    assert epsilon < 1 and sol.drive_fuel == pytest.approx(drive, rel=1e-5)
    assert sol.slack is not None and sol.slack.shape == (grid.n_points - 1,)
    assert sol.slack.max() < 1e-6


def test_speed_limit_binds_on_a_long_straight():
    """Eq. (34): the time-optimal plan on a 3 km straight runs at the speed limit, as
    TOPP-RA's does."""
    route = RouteInput(np.array([0.0, 3000.0]), np.zeros(2), "straight")
    plan = plan_route(route, LINE.replace("planner", epsilon=1.0))
    g = plan.grid
    limit = g.speed_limit.max()
    assert plan.v.max() == pytest.approx(limit, rel=1e-6)
    assert np.all(plan.v <= g.speed_limit * (1 + 1e-6))
    assert np.mean(plan.v > 0.999 * limit) > 0.3
    t_toppra, _ = toppra_time(g, plan.params)
    assert plan.summary["travel_time_s"] == pytest.approx(t_toppra, rel=5e-3)


def test_mixed_epsilon_matches_ipopt():
    """A weighted mix of time and fuel (eq. 33, epsilon 0.5) on a 300 m radius corner: the
    objective is IPOPT's on the same grid (1e-4)."""
    plan = plan_route(RouteInput(*CORNER.points(), "corner"),
                      LINE.replace("planner", epsilon=0.5))
    g = plan.grid
    oracle = ipopt_plan(g.s, g.curvature, g.speed_limit, plan.params, 0.5, None)
    assert oracle["status"] == "Solve_Succeeded"
    mine = paper_model.objective(g.s, plan.v**2, plan.torque_left[:-1], plan.torque_right[:-1],
                                 plan.params, 0.5)
    assert mine["objective"] == pytest.approx(oracle["objective"], rel=1e-4)
    dv = np.abs(plan.v - np.sqrt(oracle["b"]))
    assert dv.max() < 0.02


def test_time_optimal_solve_has_no_fuel_terms(corner_solve):
    """epsilon 1: eq. (33) is the travel time alone, and the drive fuel is not modelled
    (0, as the cvxpy reference reports it)."""
    sol = clarabel_backend.solve(dataclasses.replace(corner_solve, epsilon=1.0,
                                                     heat_limit=None))
    assert sol.status == "optimal"
    assert sol.drive_fuel == 0.0
    assert sol.objective == pytest.approx(sol.travel_time, rel=1e-12)
    dt = paper_model.interval_times(corner_solve.grid.s, np.maximum(sol.b, 0.0))
    assert sol.travel_time == pytest.approx(dt.sum(), rel=1e-5)


def test_warm_motors_match_the_reference(monkeypatch):
    """Eq. (13) from motors that start warm (15 K above ambient, 10 K under their limit): the
    sequential loop's last solve, with the temperature rows, has the cvxpy reference's
    optimum, without slack."""
    from test_backends import CORNERS, recorded_solves, same_optimum

    mo = Params().motor
    params = Params().replace("motor", temperature_max=mo.ambient_temperature + 25.0,
                              initial_temperature=mo.ambient_temperature + 15.0)
    call = recorded_solves(CORNERS, params, monkeypatch)[-1]
    assert call.limits.thermal is not None
    ref, _ = same_optimum(call)
    assert ref.limit_slack["temperature"].max() < 1e-6


def test_start_state_matches_the_reference(monkeypatch):
    """A plan from a moving start state (90 m along, 5 m/s, braking at 0.3 m/s^2, as a
    replan mid-route starts): the sequential loop's solves with the start's jerk row have
    the cvxpy reference's optimum. The start row |a_0 - a_start| <= j_max dt_0 / 2 binds
    (a tighter one, dt_0 / 3, changes the optimum)."""
    from test_backends import CORNERS, same_optimum

    calls = []

    def recording(request):
        calls.append(request)
        return cvxpy_reference.solve(request)

    monkeypatch.setattr("taxi_planner.solve.diagnose.solve", cvxpy_reference.solve)
    monkeypatch.setattr(plan_sequential, "solve", recording)
    plan_route(CORNERS, Params(), start=StartState(90.0, 5.0, -0.3))
    monkeypatch.undo()
    rows = [c for c in calls
            if c.limits is not None and c.limits.dt_tangent is not None]
    assert rows and all(c.limits.start_acceleration == -0.3 for c in rows)
    for call in (rows[0], rows[-1]):
        ref, _ = same_optimum(call)
        assert ref.limit_slack["start_jerk"].max() < 1e-6


def test_steering_angle_bound_binds():
    """The nose-wheel steering bound (eq. 4 linearised) set 3 % under the peak angle of the
    unbounded plan on two 16 m radius corners: the plan keeps it, uses it and is slower."""
    from test_backends import CORNERS

    free = plan_route(CORNERS, Params())
    peak = float(np.abs(free.steering_angle).max())
    bounded = plan_route(CORNERS, Params().replace("aircraft", steering_angle_max=0.97 * peak))
    angle = np.abs(bounded.steering_angle).max()
    assert 0.97 * peak * (1 - 1e-3) <= angle <= 0.97 * peak * (1 + 1e-6)
    assert bounded.summary["travel_time_s"] > free.summary["travel_time_s"]


def test_power_tangent_is_conservative_and_exact_above_the_knee():
    """problem.power_tangent: the line c0 - k b lies below the exact limit (12) at every
    speed; it touches it at b_hat where b_hat is above the wheel's knee; below the knee it is
    the knee's tangent, at least T_max up to the knee (so the torque bound (11) alone binds
    there) and of a bounded slope, where the tangent at b_hat itself would cap b at 3 b_hat
    with slopes of up to 1e10."""
    from taxi_planner.solve.problem import power_tangent

    params = Params()
    mo, ac = params.motor, params.aircraft
    factor = np.array([1.0, 1.0, 0.8, 1.2, 1.0, 1.0])
    b_hat = np.array([0.0, 1e-6, 4.0, 20.0, 100.0, 300.0])
    c0, k = power_tangent(b_hat, factor, params)
    pr = mo.power_max * ac.wheel_radius / factor
    knee = (pr / mo.torque_max) ** 2
    b = np.linspace(1e-4, 400.0, 4001)[:, None]
    exact = pr / np.sqrt(b)
    assert np.all(c0 - k * b <= exact * (1 + 1e-12))
    above = b_hat > knee
    assert above.tolist() == [False, False, False, False, True, True]
    np.testing.assert_allclose((c0 - k * b_hat)[above], (pr / np.sqrt(b_hat))[above], rtol=1e-12)
    np.testing.assert_allclose((c0 - k * knee)[~above], mo.torque_max, rtol=1e-12)
    low = (c0 - k * np.minimum(b, knee))[:, ~above]
    assert np.all(low >= mo.torque_max * (1 - 1e-12))
    assert k.max() <= 0.5 * mo.torque_max / knee.min() * (1 + 1e-12)
    stops = np.array([1])
    c0s, ks = power_tangent(b_hat, factor, params, stops)
    assert (c0s[1], ks[1]) == (mo.torque_max, 0.0)
