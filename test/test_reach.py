"""The reachability back end (solve/reach.py) against the cvxpy reference and Clarabel.

On its time-optimal case (eps 1, no heat budget, zero sideslip, no flyability limits) it
must give the reference's optimum to 1e-6 (issue 9) and the same status on an infeasible
problem; its profile must lie above every feasible one (the greatest element, so above
Clarabel's optimum too), and every other call must be refused, never answered wrongly.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import replace

import cvxpy_reference
import numpy as np
import pytest
from conftest import PAPER
from test_backends import FIRST_TURN, recorded_solves, solver_objective, tight

from taxi_planner.apps.table2 import table2_params
from taxi_planner.errors import InputError
from taxi_planner.model.vehicle import EffortMap, wheel_speed_factors
from taxi_planner.plan import plan_route
from taxi_planner.route.load import RouteInput
from taxi_planner.solve import backends, problem, reach
from taxi_planner.solve.backends import backend
from taxi_planner.solve.problem import LimitRows, SteeringRows, TimeTangent

# Table II's time-optimal setup T (power line, eq. 28) and the paper model with the exact
# power limit (12), whose sequential loop poses the tangents of (12) from its second solve;
# from and to 5 m/s: near standstill the tangents' slopes make a row not monotone in speed,
# and reach declines (test_auto_takes_clarabel_where_reach_declines)
T_SETUP = table2_params().replace("planner", epsilon=1.0)
T_EXACT = PAPER.replace("planner", epsilon=1.0, power_model="exact",
                       start_speed=5.0, end_speed=5.0)
# a straight 600 m with a hold-short stop of 30 s halfway (v = 0 there, eq. 30 plus the dwell)
STOP = RouteInput(np.linspace(0.0, 600.0, 7), np.zeros(7), "stop",
                  dwell=np.array([0.0, 0.0, 0.0, 30.0, 0.0, 0.0, 0.0]))


def solve_all(call):
    """(reference, clarabel, reach) on one recorded solve, the conic ones at TIGHT tolerances."""
    request = tight(call)
    ref = cvxpy_reference.solve(request)
    clar = backend("clarabel")(request)
    return ref, clar, reach.solve(request)


@pytest.fixture(scope="module")
def t_calls(reference_route):
    with pytest.MonkeyPatch.context() as patch:
        return {"reference T": recorded_solves(reference_route, T_SETUP, patch, 1)[0],
                "first turn, tangents of (12)": recorded_solves(FIRST_TURN, T_EXACT, patch, 2)[1],
                "a hold-short stop": recorded_solves(STOP, T_SETUP, patch, 1)[0]}


@pytest.mark.parametrize("case", ["reference T", "first turn, tangents of (12)",
                                  "a hold-short stop"])
def test_same_optimum_as_the_reference(t_calls, case):
    call = t_calls[case]
    assert (call.tangent_at is not None) == ("tangents" in case)
    ref, clar, sol = solve_all(call)
    assert ref.status == clar.status == sol.status == "optimal"
    assert sol.objective == pytest.approx(ref.objective, rel=1e-6)
    assert solver_objective(call, sol) == pytest.approx(solver_objective(call, ref), rel=1e-6)
    # the greatest profile: at or above every feasible one, the conic optima included
    b_max = ref.b.max()
    assert np.all(sol.b >= clar.b - 1e-6 * b_max) and np.all(sol.b >= ref.b - 1e-6 * b_max)
    assert np.abs(sol.b - ref.b).max() < 1e-3 * b_max
    # its efforts are eqs. (23)-(25) of its own b, within every bound of its rows
    grid, effort, params = call.grid, call.effort, call.params
    cy, cx, g = reach.rows(grid, effort, params, call.tangent_at, b_max)
    x = sol.b / b_max
    assert np.all(cy * x[1:, None] + cx * x[:-1, None] <= g + 1e-9)
    assert np.all(sol.b <= grid.speed_limit**2 * (1 + 1e-12))
    # every back end holds the nose-gear bound at both ends' b of each interval (conic.build)
    for each in (ref, clar, sol):
        for end in (each.b[:-1], each.b[1:]):
            force = effort.A[:, 2] * each.a + effort.B[:, 2] * end + effort.C[:, 2]
            assert np.abs(force).max() <= params.aircraft.nose_force_max * (1 + 1e-6)
    dwell = 0.0 if grid.dwell is None else grid.dwell.sum()
    assert sol.travel_time == pytest.approx(
        np.sum(2 * grid.ds / (np.sqrt(sol.b[:-1]) + np.sqrt(sol.b[1:]))) + dwell, rel=1e-12)
    assert np.all(sol.b[grid.stops] == 0.0) and (dwell > 0) == ("stop" in case)
    # no fuel term (eps = 1) and no heat budget: the reference's values for those
    assert sol.drive_fuel == ref.drive_fuel == 0.0
    assert np.isnan(sol.heat).all() and np.isnan(ref.heat).all() and len(sol.heat) == 2


def short_call(monkeypatch, speed_limit, speed):
    """The recorded first solve on a straight 30 m (4 nodes) at one speed limit, from and to
    `speed`."""
    params = T_SETUP.replace("planner", start_speed=speed, end_speed=speed,
                             speed_limit_straight=speed_limit)
    short = RouteInput(np.linspace(0.0, 30.0, 4), np.zeros(4), "short")
    return recorded_solves(short, params, monkeypatch, 1)[0]


def test_a_slow_route_has_its_closed_form_time(monkeypatch):
    """At 0.4 m/s throughout (limit, start and end speed), 30 m take 75 s: every interval's
    v_k + v_k+1 = 0.8 m/s is small but not at rest, and the plan is optimal."""
    sol = reach.solve(short_call(monkeypatch, 0.4, 0.4))
    assert sol.status == "optimal"
    assert sol.travel_time == pytest.approx(75.0, rel=1e-9)
    np.testing.assert_allclose(sol.b, 0.16, rtol=1e-9)


def test_neighbouring_stops_are_infeasible(t_calls):
    """Two hold-short stops on neighbouring nodes leave an interval at rest: no finite time
    (eq. 30), so reach says infeasible even though its passes find the profile."""
    call = t_calls["a hold-short stop"]
    grid = call.grid
    k = int(grid.stops[0])
    dwell = grid.dwell.copy()
    dwell[k + 1] = 10.0
    together = dataclasses.replace(grid, dwell=dwell)
    assert reach.solve(replace(call, grid=together)).status == "infeasible"


def test_reported_times_are_the_calls_own(t_calls):
    """setup_time and solve_time are durations within the call: each non-negative, together
    no longer than the call's wall time."""
    call = t_calls["a hold-short stop"]
    t0 = time.perf_counter()
    sol = reach.solve(call)
    wall = time.perf_counter() - t0
    assert sol.status == "optimal"
    assert 0.0 <= sol.setup_time and 0.0 <= sol.solve_time
    assert sol.setup_time + sol.solve_time <= wall


@pytest.mark.parametrize("tangents", [False, True], ids=["power line", "tangents of (12)"])
def test_rows_are_the_bounds_of_each_interval(t_calls, tangents):
    """At random (x_k, x_k+1) on every interval, the 16 rows c_y x_k+1 + c_x x_k - g are
    exactly the 16 bounds of that interval, computed here from the efforts: +-T_l, +-T_r
    (at b_mid) within 1 (eq. 11), +-F_yf at b_k and at b_k+1 within 1, and +-T_l, +-T_r
    within the power cap at b_k and at b_k+1 (eq. 28, or the tangents of (12): T_max at the
    hold-short stop). On the stop route, with a nose force made to depend on a (the
    model's does not), so that every coefficient of the rows is in play."""
    call = t_calls["a hold-short stop"]
    grid, effort, params = call.grid, call.effort, call.params
    ac, mo = params.aircraft, params.motor
    A = effort.A.copy()
    A[:, 2] = 0.5 * ac.nose_force_max / mo.torque_max * effort.A[:, 0]
    bent = EffortMap(A, effort.B, effort.C)
    b_ref = float(grid.speed_limit.max()) ** 2
    tangent_at = 0.5 * grid.speed_limit**2 if tangents else None
    cy, cx, g = reach.rows(grid, bent, params, tangent_at, b_ref)
    assert cy.shape == cx.shape == g.shape == (grid.n_points - 1, 16)
    xk, xk1 = np.random.default_rng(0).uniform(0.0, 1.0, (2, grid.n_points - 1))
    have = cy * xk1[:, None] + cx * xk[:, None] - g
    bk, bk1 = b_ref * xk, b_ref * xk1
    a = (bk1 - bk) / (2 * grid.ds)
    torque = (A[:, :2] * a[:, None] + effort.B[:, :2] * ((bk + bk1) / 2)[:, None]
              + effort.C[:, :2]) / mo.torque_max
    want = [torque - 1, -torque - 1]
    for b in (bk, bk1):
        nose = (A[:, 2] * a + effort.B[:, 2] * b + effort.C[:, 2]) / ac.nose_force_max
        want += [nose[:, None] - 1, -nose[:, None] - 1]
    for end, b in ((0, bk), (1, bk1)):
        if tangents:
            caps = []
            for factor in wheel_speed_factors(grid.curvature, ac):
                c0, k = problem.power_tangent(tangent_at, factor, params, grid.stops)
                node = np.arange(end, grid.n_points - 1 + end)
                caps.append(c0[node] - k[node] * b)
            cap = np.column_stack(caps) / mo.torque_max
        else:
            cap = ((mo.torque_max - mo.power_slope * (b - mo.power_knee)) / mo.torque_max
                   )[:, None] * np.ones((1, 2))
        want += [torque - cap, -torque - cap]
    want = np.concatenate(want, axis=1)
    np.testing.assert_allclose(np.sort(have, axis=1), np.sort(want, axis=1), rtol=0, atol=1e-9)
    if tangents:  # the stop's cap is T_max, no slope: no nan from its zero slope either
        assert np.all(np.isfinite(cy)) and np.all(np.isfinite(cx))


def test_infeasible_problem_has_the_same_status(monkeypatch):
    """From 15 m/s to rest in 30 m (3.75 m/s^2, beyond the motors' braking): Clarabel, the
    reference and reach all say infeasible."""
    params = T_SETUP.replace("planner", start_speed=15.0, end_speed=0.0,
                             speed_limit_straight=15.0)
    short = RouteInput(np.linspace(0.0, 30.0, 4), np.zeros(4), "short")
    call = recorded_solves(short, params, monkeypatch, 1)[0]
    ref, clar, sol = solve_all(call)
    assert ref.status == clar.status == sol.status == "infeasible"


def test_a_boundary_speed_above_its_speed_limit_is_infeasible(t_calls):
    """Route preparation refuses one before any solve; the solvers see the row
    v_0^2 <= limit^2 (34) with no variable in it, and say infeasible alike."""
    call = t_calls["reference T"]
    fast = replace(call, params=call.params.replace(
        "planner", start_speed=float(call.grid.speed_limit[0]) + 0.5))
    assert reach.solve(fast).status == "infeasible"
    assert backend("clarabel")(fast).status == "infeasible"


def test_a_start_above_its_limit_is_infeasible_where_the_rest_is_not(monkeypatch):
    """The same on a straight 30 m at 12 m/s from start to end (limit 15 m/s): only the start
    node's controllable set is empty; every other node's is bounded away from rest, so no
    interval at rest can give the infeasibility away instead."""
    call = short_call(monkeypatch, 15.0, 12.0)
    assert reach.solve(call).status == "optimal"
    fast = replace(call, params=call.params.replace("planner", start_speed=15.5))
    assert reach.solve(fast).status == "infeasible"
    assert backend("clarabel")(fast).status == "infeasible"


def test_plans_through_auto_use_reach_where_it_applies(monkeypatch, reference_route):
    """auto takes reach for the T setup, and Clarabel for the fuel-optimal C; the plans
    are the same as Clarabel's, verified."""
    used = []
    real = reach.solve

    def spy(request):
        sol = real(request)
        used.append(sol.status)
        return sol

    monkeypatch.setattr(reach, "solve", spy)
    fast = plan_route(reference_route, T_SETUP).summary
    assert used == ["optimal"]
    conic = plan_route(reference_route, T_SETUP.replace("planner", solver="clarabel")).summary
    assert fast["travel_time_s"] == pytest.approx(conic["travel_time_s"], rel=1e-6)
    plan_route(reference_route, table2_params())
    assert used[1:] == [reach.UNSUPPORTED]


def test_exact_power_tangents_are_solved_by_reach(monkeypatch):
    """The tangents of the exact power limit (12) are taken at the wheel's power knee where
    the previous speed is below it (problem.power_tangent), so even from the paper's 0.1
    m/s boundary speeds every row stays monotone in speed: reach solves every solve of the
    sequential loop, and the plan is Clarabel's."""
    said = []
    real = reach.solve

    def spy(request):
        sol = real(request)
        said.append((sol.status, reach.why_unsupported(request)))
        return sol

    monkeypatch.setattr(reach, "solve", spy)
    params = PAPER.replace("planner", epsilon=1.0, power_model="exact")
    assert params.planner.start_speed == params.planner.end_speed == 0.1
    plan = plan_route(FIRST_TURN, params)
    assert len(said) >= 2 and said == [("optimal", None)] * len(said)
    assert plan.summary["solver"] == "reach"
    conic = plan_route(FIRST_TURN, params.replace("planner", solver="clarabel")).summary
    assert plan.summary["travel_time_s"] == pytest.approx(conic["travel_time_s"], rel=1e-6)


def test_auto_takes_a_conic_back_end_where_reach_declines(t_calls):
    """A solve reach declines (an effort row made not monotone in speed by hand): auto
    solves it with its conic back end, Clarabel, and says so."""
    call = t_calls["reference T"]
    effort, params = call.effort, call.params
    bent = type(effort)(effort.A.copy(), effort.B.copy(), effort.C)
    bent.A[10, 2], bent.B[10, 2] = 1e5, -1e5
    auto = backends.solve(replace(call, effort=bent,
                                  params=params.replace("planner", solver="auto")))
    direct = backends.solve(replace(call, effort=bent,
                                    params=params.replace("planner", solver="clarabel")))
    assert reach.solve(replace(call, effort=bent)).status == reach.UNSUPPORTED
    assert auto.backend == backends.AUTO == direct.backend == "clarabel"
    assert auto.status == "optimal"
    assert auto.objective == pytest.approx(direct.objective, rel=1e-6)


@pytest.mark.parametrize("change, reason", [
    ({"epsilon": 0.5}, "planner.epsilon = 0.5"),
    ({"heat_limit": 1e10}, "heat budget"),
])
def test_other_problems_are_refused(t_calls, change, reason):
    """reach answers any other call 'unsupported'; named explicitly it is an InputError
    that says why, never a wrong answer."""
    call = replace(t_calls["reference T"], **change)
    assert reach.solve(call).status == "unsupported"
    assert reason in reach.why_unsupported(call)
    named = replace(call, params=call.params.replace("planner", solver="reach"))
    with pytest.raises(InputError, match=f"planner.solver = reach .*{reason}"):
        backends.solve(named)


def test_flyability_limit_rows_are_refused(t_calls):
    """A jerk or steering-rate limit brings rate rows (on the interval-time tangent), which
    couple three nodes: reach refuses the call; without those limits the tangent alone is
    not a row and reach solves it."""
    call = t_calls["reference T"]
    n = call.grid.n_points
    tangent = TimeTangent(dt=np.ones(n - 1), slope_start=np.zeros(n - 1),
                          slope_end=np.zeros(n - 1), b=np.ones(n))
    rated = replace(call, limits=LimitRows(dt_tangent=tangent))
    assert reach.solve(rated).status == "optimal"
    for section, key in (("planner", "jerk_max"), ("aircraft", "steering_rate_max")):
        limited = replace(rated, params=call.params.replace(section, **{key: 0.5}))
        assert reach.solve(limited).status == "unsupported"
        assert reach.why_unsupported(limited) == (
            "flyability limit rows")


def _stop_call_with(t_calls, change):
    """The stop route's call with one more feature that reach does not solve."""
    call = t_calls["a hold-short stop"]
    grid, effort, params = call.grid, call.effort, call.params
    n = grid.n_points
    if change == "steering":
        zeros = np.zeros(n - 1)
        steering = SteeringRows(angle=zeros, d_force=zeros, d_beta=zeros, d_dbeta=zeros,
                                force=zeros, beta=zeros, dbeta=zeros)
        return replace(call, limits=LimitRows(steering=steering),
                       params=params.replace("aircraft", steering_angle_max=0.5))
    if change == "reversal":
        steps = (np.array([3]), np.array([1.0]))
        return replace(call, limits=LimitRows(reversal=(steps, (np.zeros(0, int),
                                                                np.zeros(0)))))
    if change == "elastic":
        return replace(call, elastic=1.0)
    if change == "sideslip":
        return replace(call, effort=EffortMap(effort.A, effort.B, effort.C,
                                              D_beta=np.zeros_like(effort.A),
                                              D_dbeta=np.zeros_like(effort.A)))
    due = np.full(n, np.nan)  # a deadline
    due[-1] = 1e3
    return replace(call, grid=dataclasses.replace(grid, deadline=due))


@pytest.mark.parametrize("change, reason", [
    ("steering", "flyability limit rows"),
    ("reversal", "flyability limit rows"),
    ("elastic", "elastic bounds"),
    ("sideslip", "free sideslip"),
    ("deadline", "required arrival times"),
])
def test_other_rows_are_refused(t_calls, change, reason):
    """Steering-angle rows (with a steering-angle bound), reversal rows, elastic bounds, a
    free sideslip and deadlines each make conic.build add rows that reach does not have:
    it answers 'unsupported' and says why."""
    call = _stop_call_with(t_calls, change)
    assert reach.solve(call).status == "unsupported"
    assert reason in reach.why_unsupported(call)


def test_limit_rows_that_add_no_rows_are_solved(t_calls):
    """Steering rows without a steering-angle bound, and reversal rows with no steps, add
    no row to conic.build's problem (conic.build): reach solves those calls, with the plain
    call's optimum."""
    call = t_calls["a hold-short stop"]
    n = call.grid.n_points
    plain = reach.solve(call)
    empty = (np.zeros(0, int), np.zeros(0))
    zeros = np.zeros(n - 1)
    steering = SteeringRows(angle=zeros, d_force=zeros, d_beta=zeros, d_dbeta=zeros,
                            force=zeros, beta=zeros, dbeta=zeros)
    for limits in (LimitRows(steering=steering), LimitRows(reversal=(empty, empty))):
        assert call.params.aircraft.steering_angle_max is None
        assert reach.why_unsupported(replace(call, limits=limits)) is None
        sol = reach.solve(replace(call, limits=limits))
        assert sol.status == plain.status == "optimal"
        np.testing.assert_array_equal(sol.b, plain.b)


def test_the_lattice_check_judges_the_calls_own_power_caps(t_calls):
    """The tangents of (12) are steeper than the power line (28) at low speed. An interval
    whose torque's acceleration term (A / 2 ds - B / 2) lies between the two slopes is a
    lattice under the line but not under the tangents (the cap row at b_k then rises with
    both b_k and b_k+1): why_unsupported must judge the tangents the call has, as solve."""
    call = t_calls["first turn, tangents of (12)"]
    grid, effort, params = call.grid, call.effort, call.params
    tangent_at = call.tangent_at
    slopes = np.column_stack([problem.power_tangent(tangent_at, factor, params)[1]
                              for factor in wheel_speed_factors(grid.curvature, params.aircraft)])
    j = int(np.argmax(slopes[:-1].min(axis=1)))
    assert slopes[j].min() > 2 * params.motor.power_slope
    A = effort.A.copy()
    middle = (slopes[j] + params.motor.power_slope) / 2
    A[j, :2] = 2 * grid.ds[j] * (effort.B[j, :2] / 2 + middle)
    bent = EffortMap(A, effort.B, effort.C)
    b_ref = float(grid.speed_limit.max()) ** 2
    line = reach.rows(grid, bent, params, None, b_ref)
    assert reach._not_lattice(grid, line[0], line[1]) is None  # the line alone would pass
    assert reach.solve(replace(call, effort=bent)).status == "unsupported"
    assert "not monotone in speed" in reach.why_unsupported(replace(call, effort=bent))


def test_rows_not_monotone_in_speed_are_refused(t_calls):
    """An interval whose nose-gear row is not monotone in speed (here made so by hand) is
    not a lattice: the greatest profile need not exist, so reach declines, and says where
    (that interval's s, one interval); also where the row is only barely not monotone."""
    call = t_calls["reference T"]
    grid, effort, params = call.grid, call.effort, call.params
    bent = type(effort)(effort.A.copy(), effort.B.copy(), effort.C)
    bent.A[10, 2], bent.B[10, 2] = 1e5, -1e5  # F_yf rises with a, falls with b
    assert reach.solve(replace(call, effort=bent)).status == "unsupported"
    why = reach.why_unsupported(replace(call, effort=bent))
    assert f"an effort row at s = {grid.s[10]:.1f} m is not monotone in speed" in why
    assert f"(1 of {grid.n_points - 1} intervals)" in why
    # barely so: the nose-gear row at b_k rises with x_k and x_k+1 by 0.1 and 0.01 of its
    # bound (c_y c_x = 0.001 > 0), on interval 20
    slight = type(effort)(effort.A.copy(), effort.B.copy(), effort.C)
    b_ref = float(grid.speed_limit.max()) ** 2
    force = params.aircraft.nose_force_max
    slight.A[20, 2] = 0.01 * 2 * grid.ds[20] * force / b_ref
    slight.B[20, 2] = 0.11 * force / b_ref
    cy, cx, _ = reach.rows(grid, slight, params, call.tangent_at, b_ref)
    assert 0.0 < (cy * cx)[20].max() < 1.0
    assert reach.solve(replace(call, effort=slight)).status == "unsupported"
    assert f"s = {grid.s[20]:.1f} m" in reach.why_unsupported(replace(call, effort=slight))


@pytest.mark.skipif(not hasattr(reach._passes, "py_func"),
                    reason="numba is not installed (or disabled): only the Python passes run")
def test_compiled_passes_are_the_python_ones(t_calls):
    call = t_calls["reference T"]
    grid, effort, params = call.grid, call.effort, call.params
    b_ref = float(grid.speed_limit.max()) ** 2
    cy, cx, g = reach.rows(grid, effort, params, None, b_ref)
    lo, hi = np.zeros(grid.n_points), grid.speed_limit**2 / b_ref
    fast, k = reach._passes(cy, cx, g, lo, hi, reach.TOL)
    slow, k_py = reach._passes.py_func(cy, cx, g, lo, hi, reach.TOL)
    assert k == k_py == -1
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
