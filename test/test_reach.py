"""The reachability back end (solve/reach.py) against the cvxpy reference and Clarabel.

On its time-optimal case (eps 1, no heat budget, zero sideslip, no flyability limits) it
must give the reference's optimum to 1e-6 (issue 9) and the same status on an infeasible
problem; its profile must lie above every feasible one (the greatest element, so above
Clarabel's optimum too), and every other call must be refused, never answered wrongly.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PAPER
from test_backends import FIRST_TURN, TIGHT, recorded_solves, solver_objective

from taxi_planner.apps.table2 import table2_params
from taxi_planner.errors import InputError
from taxi_planner.plan import plan_route
from taxi_planner.route.load import RouteInput
from taxi_planner.solve import backends, problem, reach
from taxi_planner.solve.backends import backend
from taxi_planner.solve.problem import LimitRows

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
    args, kwargs = call
    with pytest.MonkeyPatch.context() as patch:
        for key, value in TIGHT.items():
            patch.setitem(problem.SOLVER_OPTS, key, value)
        ref = backend("cvxpy")(*args, **kwargs)
        clar = backend("clarabel")(*args, **kwargs)
    return ref, clar, reach.solve(*args, **kwargs)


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
    assert (call[1]["tangent_at"] is not None) == ("tangents" in case)
    ref, clar, sol = solve_all(call)
    assert ref.status == clar.status == sol.status == "optimal"
    assert sol.objective == pytest.approx(ref.objective, rel=1e-6)
    assert solver_objective(call, sol) == pytest.approx(solver_objective(call, ref), rel=1e-6)
    # the greatest profile: at or above every feasible one, the conic optima included
    b_max = ref.b.max()
    assert np.all(sol.b >= clar.b - 1e-6 * b_max) and np.all(sol.b >= ref.b - 1e-6 * b_max)
    assert np.abs(sol.b - ref.b).max() < 1e-3 * b_max
    # its efforts are eqs. (23)-(25) of its own b, within every bound of its rows
    grid, effort, params = call[0][:3]
    cy, cx, g = reach.rows(grid, effort, params, call[1]["tangent_at"], b_max)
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
    args, kwargs = t_calls["reference T"]
    grid, effort, params = args[:3]
    fast = params.replace("planner", start_speed=float(grid.speed_limit[0]) + 0.5)
    assert reach.solve(grid, effort, fast, *args[3:], **kwargs).status == "infeasible"
    assert backend("clarabel")(grid, effort, fast, *args[3:], **kwargs).status == "infeasible"


def test_plans_through_auto_use_reach_where_it_applies(monkeypatch, reference_route):
    """auto takes reach for the T setup, and Clarabel for the fuel-optimal C; the plans
    are the same as Clarabel's, verified."""
    used = []
    real = reach.solve

    def spy(*args, **kwargs):
        sol = real(*args, **kwargs)
        used.append(sol.status)
        return sol

    monkeypatch.setattr(reach, "solve", spy)
    fast = plan_route(reference_route, T_SETUP).summary
    assert used == ["optimal"]
    conic = plan_route(reference_route, T_SETUP.replace("planner", solver="clarabel")).summary
    assert fast["travel_time_s"] == pytest.approx(conic["travel_time_s"], rel=1e-6)
    plan_route(reference_route, table2_params())
    assert used[1:] == [reach.UNSUPPORTED]


def test_auto_takes_clarabel_where_reach_declines(monkeypatch):
    """The exact power limit's tangents at the paper's 0.1 m/s boundary speeds are steep
    enough to make a torque row not monotone in speed: reach declines those solves, auto
    solves them with Clarabel, and the plan is verified (plan_route raises otherwise)."""
    said = []
    real = reach.solve

    def spy(*args, **kwargs):
        sol = real(*args, **kwargs)
        said.append((sol.status, reach.why_unsupported(*args, **kwargs)))
        return sol

    monkeypatch.setattr(reach, "solve", spy)
    params = PAPER.replace("planner", epsilon=1.0, power_model="exact")
    assert params.planner.start_speed == params.planner.end_speed == 0.1
    plan = plan_route(FIRST_TURN, params)
    assert said[0] == ("optimal", None)  # the first solve has no tangents yet
    declined = [why for status, why in said if status == reach.UNSUPPORTED]
    assert declined and all("not monotone in speed" in why for why in declined)
    assert plan.summary["solver"] == "clarabel"


@pytest.mark.parametrize("change, reason", [
    ({"epsilon": 0.5}, "planner.epsilon = 0.5"),
    ({"heat_limit": 1e10}, "heat budget"),
])
def test_other_problems_are_refused(t_calls, change, reason):
    """reach answers any other call 'unsupported'; named explicitly it is an InputError
    that says why, never a wrong answer."""
    args, kwargs = t_calls["reference T"]
    grid, effort, params, epsilon, heat = args[:5]
    epsilon, heat = change.get("epsilon", epsilon), change.get("heat_limit", heat)
    assert reach.solve(grid, effort, params, epsilon, heat, **kwargs).status == "unsupported"
    assert reason in reach.why_unsupported(grid, effort, params, epsilon, heat, **kwargs)
    named = params.replace("planner", solver="reach")
    with pytest.raises(InputError, match=f"planner.solver = reach .*{reason}"):
        backends.solve(grid, effort, named, epsilon, heat, **kwargs)


def test_flyability_limit_rows_are_refused(t_calls):
    """A jerk or steering-rate limit brings rate rows (on the interval-time tangent), which
    couple three nodes: reach refuses the call; without those limits the tangent alone is
    not a row and reach solves it."""
    args, kwargs = t_calls["reference T"]
    grid, effort, params = args[:3]
    n = grid.n_points
    tangent = (np.ones(n - 1), np.zeros(n - 1), np.zeros(n - 1), np.ones(n))
    rated = {**kwargs, "limits": LimitRows(dt_tangent=tangent)}
    assert reach.solve(grid, effort, params, *args[3:], **rated).status == "optimal"
    for section, key in (("planner", "jerk_max"), ("aircraft", "steering_rate_max")):
        limited = params.replace(section, **{key: 0.5})
        assert reach.solve(grid, effort, limited, *args[3:], **rated).status == "unsupported"
        assert reach.why_unsupported(grid, effort, limited, *args[3:], **rated) == (
            "flyability limit rows")


def test_rows_not_monotone_in_speed_are_refused(t_calls):
    """An interval whose nose-gear row is not monotone in speed (here made so by hand) is
    not a lattice: the greatest profile need not exist, so reach declines."""
    args, kwargs = t_calls["reference T"]
    grid, effort, params = args[:3]
    bent = type(effort)(effort.A.copy(), effort.B.copy(), effort.C)
    bent.A[10, 2], bent.B[10, 2] = 1e5, -1e5  # F_yf rises with a, falls with b
    assert reach.solve(grid, bent, params, *args[3:], **kwargs).status == "unsupported"
    assert "not monotone in speed" in reach.why_unsupported(grid, bent, params, *args[3:],
                                                            **kwargs)


@pytest.mark.skipif(not hasattr(reach._passes, "py_func"),
                    reason="numba is not installed (or disabled): only the Python passes run")
def test_compiled_passes_are_the_python_ones(t_calls):
    args, kwargs = t_calls["reference T"]
    grid, effort, params = args[:3]
    b_ref = float(grid.speed_limit.max()) ** 2
    cy, cx, g = reach.rows(grid, effort, params, None, b_ref)
    lo, hi = np.zeros(grid.n_points), grid.speed_limit**2 / b_ref
    fast, k = reach._passes(cy, cx, g, lo, hi, reach.TOL)
    slow, k_py = reach._passes.py_func(cy, cx, g, lo, hi, reach.TOL)
    assert k == k_py == -1
    np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)
