"""Every solver back end gives the plans of the cvxpy reference model (issue 9;
test/cvxpy_reference.py, an oracle written in cvxpy from the paper).

The test problems are the planner's own: the solves that plan_route poses (recorded), on the
reference route with the paper's model (Table II: power line (28), eps 0 and 1, the heat
budget (29)) and with the default model (first solve), on a short route through the whole
sequential loop with every flyability limit (a later solve with thermal, tangent, steering
and reversal rows), an elastic solve whose slack is nonzero, and an infeasible one. Each back
end must reach the reference's optimum to 1e-6 relative with the same status.
"""

from __future__ import annotations

import dataclasses

import cvxpy_reference
import numpy as np
import pytest
from conftest import PAPER

from taxi_planner.apps.table2 import HEAT_LIMIT_HT, table2_params
from taxi_planner.errors import InfeasibleError, InputError
from taxi_planner.params import SOLVERS, Params, params_from_dict
from taxi_planner.plan import plan_route
from taxi_planner.plan import sequential as plan_sequential
from taxi_planner.route.load import RouteInput
from taxi_planner.route.reference import ReferenceRoute
from taxi_planner.solve import conic, problem
from taxi_planner.solve.backends import AUTO, BACKENDS, backend
from taxi_planner.solve.cones import ConeBuilder
from taxi_planner.solve.problem import LIMIT_WEIGHT, SMOOTHING, Request

# reach solves the time-optimal case only, and test_reach holds it to the reference there.
OTHERS = [name for name in BACKENDS if name != "reach"]
OBJECTIVE_TOL = 1e-6  # relative, the issue's
# The comparisons solve to a 1e-7 gap: at the planner's own 1e-6 (params.Solver) each answer
# lies within 1e-6 of the optimum, so two of them differ by up to a few 1e-6 (observed
# 3.5e-6); at 1e-7 they agree to about 1e-7.
TIGHT = dict(gap_tolerance_abs=1e-7, gap_tolerance_rel=1e-7, feasibility_tolerance=1e-8)
# a short route with two right-angle corners (fillets of R = 16 m): 89 grid points
CORNERS = RouteInput(np.array([0.0, 400.0, 400.0, 700.0]), np.array([0.0, 0.0, 300.0, 300.0]),
                     "corners")
# a straight 300 m line, planned to end at rest as the ROS node does (planner.end_speed 0)
LINE = RouteInput(np.linspace(0.0, 300.0, 4), np.zeros(4), "line")
AT_REST = Params().replace("planner", end_speed=0.0)
# the reference route's first turn between halves of its first two straights: 298 points
_REF = ReferenceRoute()
FIRST_TURN = RouteInput(*ReferenceRoute(
    straights=(_REF.straights[0] * 0.5, _REF.straights[1] * 0.5), radii=_REF.radii[:1],
    angles_deg=_REF.angles_deg[:1]).points(), "first turn")


class _Enough(Exception):
    pass


def recorded_solves(route: RouteInput, params: Params, monkeypatch,
                    count: int | None = None) -> list[Request]:
    """The request of every convex solve that planning the route poses (the sequential
    loop's and the diagnosis's), or of the first `count`, solved along the way by the
    reference (so that the problems do not depend on the back ends under test)."""
    calls = []

    def recording(request):
        if len(calls) == count:
            raise _Enough
        calls.append(request)
        return cvxpy_reference.solve(request)

    with monkeypatch.context() as patch:
        patch.setattr(plan_sequential, "solve", recording)
        patch.setattr("taxi_planner.solve.diagnose.solve", recording)
        try:
            plan_route(route, params)
        except (InfeasibleError, _Enough):
            pass
    return calls


def solver_objective(call: Request, sol) -> float:
    """The objective each back end minimises (cvxpy_reference.solve): eq. (33) over its scale,
    plus the elastic and limit penalties and the smoothing term, at the solution."""
    grid, params, epsilon = call.grid, call.params, call.epsilon
    elastic = call.elastic or 0.0
    cost_scale = (epsilon + (1 - epsilon) * params.apu.idle_fuel_flow) * (
        (grid.s[-1] - grid.s[0]) / grid.speed_limit.max())  # a start state: s[0] > 0
    return float(sol.objective / cost_scale
                 + (0.0 if sol.slack is None else elastic * sol.slack.sum())
                 + LIMIT_WEIGHT * sum(v.sum() for v in sol.limit_slack.values())
                 + SMOOTHING * np.abs(np.diff(sol.a)).sum())


def tight(call: Request) -> Request:
    """The recorded solve at TIGHT tolerances (its params' solver section)."""
    return dataclasses.replace(call, params=call.params.replace("solver", **TIGHT))


def same_optimum(call, status: str = "optimal", others: list[str] = OTHERS):
    """Every back end against the reference on one recorded solve, at TIGHT tolerances: the
    reference's status is `status`; each back end's status, its objective and its solver
    objective (with the penalties; 1e-6 relative) are the same."""
    request = tight(call)
    ref = cvxpy_reference.solve(request)
    sols = {name: backend(name)(request) for name in others}
    assert ref.status == status
    for name, sol in sols.items():
        assert sol.status == ref.status, name
        if status != "optimal":
            continue
        assert solver_objective(call, sol) == pytest.approx(solver_objective(call, ref),
                                                            rel=OBJECTIVE_TOL), name
        if ref.slack is None or ref.slack.max() < 1e-6:
            assert sol.objective == pytest.approx(ref.objective, rel=OBJECTIVE_TOL), name
        # time and drive fuel each only to what 1e-6 of the objective leaves them: the
        # drive fuel is a small share of the fuel objective
        assert sol.travel_time == pytest.approx(ref.travel_time, rel=1e-4), name
        assert sol.drive_fuel == pytest.approx(ref.drive_fuel, rel=1e-4, abs=1e-9), name
    return ref, sols


@pytest.fixture(scope="module")
def reference_calls(reference_route):
    """The first solve on the reference route: the paper model with the power line (eps 0;
    eps 1 and 0 with the heat budget) and the default model."""
    with pytest.MonkeyPatch.context() as patch:
        return {name: recorded_solves(reference_route, params, patch, 1)[0] for name, params in (
            ("C", table2_params()),
            *((name, table2_params().replace("planner", epsilon=eps, heat_limit=HEAT_LIMIT_HT))
              for name, eps in (("HT", 1.0), ("HC", 0.0))),
            ("default", Params()))}


@pytest.mark.parametrize("case", ["C", "HT", "HC", "default"])
def test_reference_route_solves(reference_calls, case):
    ref, sols = same_optimum(reference_calls[case])
    if case in ("HT", "HC"):  # the heat budget binds, and each back end reports its heats
        for sol in sols.values():
            assert sol.heat == pytest.approx(ref.heat, rel=1e-4)
            assert max(sol.heat) == pytest.approx(HEAT_LIMIT_HT, rel=1e-5)


@pytest.fixture(scope="module")
def loop_calls():
    """Every solve of the sequential loop on the short route, the motors limited to 30 degC
    so that the temperature rows (13) enter."""
    params = Params().replace("motor", temperature_max=30.0)
    with pytest.MonkeyPatch.context() as patch:
        return recorded_solves(CORNERS, params, patch)


def test_first_and_later_solves_of_the_sequential_loop(loop_calls):
    first, later = loop_calls[0], loop_calls[-1]
    limits = later.limits
    # the later solve carries every kind of limit row
    assert limits.thermal is not None and limits.dt_tangent is not None
    assert limits.steering is not None
    assert sum(steps.size for steps, _ in limits.reversal) > 0
    assert later.tangent_at is not None and later.elastic is not None
    for call in (first, later):
        ref, sols = same_optimum(call)
        for sol in sols.values():
            assert np.abs(sol.b - ref.b).max() < 1e-3 * ref.b.max()


def test_elastic_solve_with_slack(monkeypatch):
    """Motors barely stronger than the rolling resistance needs (2.4 kN m each): the first
    elastic solve needs slack (at the start, observed 1.6 of T_max); the back ends agree on
    the elastic optimum and on the slack."""
    params = Params().replace("motor", torque_max=2450.0)
    call = recorded_solves(CORNERS, params, monkeypatch, 1)[0]
    assert call.elastic is not None
    ref, sols = same_optimum(call)
    assert ref.slack.max() > 0.1
    for sol in sols.values():
        assert np.abs(sol.slack - ref.slack).max() < 1e-3


def test_infeasible_problem_has_the_same_status(monkeypatch):
    """The paper model with a heat budget no plan can keep (eq. 29)."""
    params = PAPER.replace("planner", epsilon=1.0, heat_limit=1e9)
    same_optimum(recorded_solves(CORNERS, params, monkeypatch, 1)[0], status="infeasible")


@pytest.mark.parametrize("name", OTHERS)
def test_whole_plans_agree(name):
    """plan_route with each back end against the reference, with the planner's settings: the
    paper cornering model with the exact power limit (sequential tangents) on the first turn
    of the reference route to 1e-5 (observed 2e-8), and the default model on the corners to
    the loop's own tolerance (plan.SEQ_TOL): its reversal rows are collected from the
    iterates, so they and the plan depend on the solver's last digits (observed 4.5e-5); and
    a straight line that ends at rest, as the ROS node plans (each plan verified)."""
    for route, params, tol in ((FIRST_TURN, PAPER, 1e-5),
                               (CORNERS, Params(), plan_sequential.SEQ_TOL),
                               (LINE, AT_REST, plan_sequential.SEQ_TOL)):
        with pytest.MonkeyPatch.context() as patch:
            cvxpy_reference.plan_with_reference(patch)
            ref = plan_route(route, params).summary
        assert ref["solver"] == "cvxpy"
        mine = plan_route(route, params.replace("planner", solver=name)).summary
        for key in ("travel_time_s", "fuel_kg"):
            assert mine[key] == pytest.approx(ref[key], rel=tol), (name, key)


def test_conic_problem_has_the_declared_form(reference_calls):
    """Nonnegative rows, then second-order cones, no equalities; the layout covers x."""
    request = reference_calls["default"]
    problem, _ = conic.build(request)
    rows, width = problem.A.shape
    assert problem.A.format == "csc" and problem.q.shape == (width,)
    assert problem.b.shape == (rows,) and problem.n_nonneg + sum(problem.soc_dims) == rows
    assert set(problem.soc_dims) == {3}
    covered = np.concatenate([np.arange(width)[where] for where in problem.layout.values()])
    assert np.array_equal(np.sort(covered), np.arange(width))
    # eliminated: the efforts, b at the two ends; kept: b inside, beta, the epigraphs
    n = request.grid.n_points
    for name in ("b", "c"):  # b and its sqrt epigraph c only inside: the ends are fixed
        assert problem.layout[name].stop - problem.layout[name].start == n - 2
    assert {"beta", "c", "d", "sigma", "pos_l", "pos_r"} <= set(problem.layout)


def test_every_solver_name_has_a_back_end():
    assert set(SOLVERS) == {"auto", *BACKENDS} and AUTO in BACKENDS


@pytest.mark.parametrize("name", ["cvxpy", "ipm"])
def test_a_removed_back_end_is_an_input_error(name):
    """The cvxpy reference model (a test oracle now) and the removed ipm are not back ends:
    naming one is the one-line InputError that lists the choices."""
    for refuse in (lambda: params_from_dict({"planner": {"solver": name}}),
                   lambda: Params().replace("planner", solver=name)):
        with pytest.raises(InputError) as err:
            refuse()
        assert str(err.value) == (f"planner.solver = {name!r} is not one of auto, clarabel, "
                                  "reach")


def test_auto_takes_clarabel_where_reach_does_not_apply():
    """auto's conic back end is Clarabel, for the paper model's one solve and for the
    sequential loop's solves alike (reach takes only its time-optimal case). The plan says
    which, and it is Clarabel's plan."""
    one = PAPER.replace("planner", epsilon=0.0, power_model="line")
    assert not one.sequential and Params().sequential
    assert AUTO == "clarabel"
    plan = plan_route(FIRST_TURN, one).summary
    assert plan["solver"] == "clarabel"
    ref = plan_route(FIRST_TURN, one.replace("planner", solver="clarabel")).summary
    for key in ("travel_time_s", "fuel_kg"):
        assert plan[key] == pytest.approx(ref[key], rel=1e-6)
    assert plan_route(LINE, AT_REST).summary["solver"] == "clarabel"


@pytest.fixture(scope="module")
def time_optimal_calls():
    """Time-optimal paper-model solves on the first turn, where the torque bound binds from
    the 0.1 m/s start and the power limit after it: the second solve with the tangents of
    (12), and the one solve with the power line (28) under a 6 m/s limit, below the line's
    knee (moved to 6.3 m/s)."""
    exact = PAPER.replace("planner", epsilon=1.0, power_model="exact")
    line = PAPER.replace("planner", epsilon=1.0, power_model="line",
                         speed_limit_straight=6.0).replace("motor", power_knee=40.0)
    with pytest.MonkeyPatch.context() as patch:
        return {"tangents": recorded_solves(FIRST_TURN, exact, patch, 2)[1],
                "line": recorded_solves(FIRST_TURN, line, patch, 1)[0]}


@pytest.mark.parametrize("which", ["line", "tangents"])
def test_the_rows_left_out_hold_at_the_optimum(time_optimal_calls, monkeypatch, which):
    """conic.build leaves out the torque bound (11) where a cap of the power limit implies it,
    and a cap where the torque bound implies it. Against the build with every row: fewer
    rows, the same optimum, and at it every left-out row holds: |T| <= T_max (1 + slack) and
    |T| <= the cap at both ends' b (+ slack) on every interval, recomputed from the
    solution."""
    from taxi_planner.model.vehicle import wheel_speed_factors
    from taxi_planner.route.schedule import rest_nodes
    from taxi_planner.solve import clarabel_backend

    request = time_optimal_calls[which]
    grid, params = request.grid, request.params
    pruned, _ = conic.build(request)
    sol = clarabel_backend.solve(request)
    every_row = ConeBuilder.abs_le_where
    monkeypatch.setattr(ConeBuilder, "abs_le_where", lambda cones, x, bound, rows: every_row(
        cones, x, bound, np.ones_like(rows, dtype=bool)))
    full, _ = conic.build(request)
    ref = clarabel_backend.solve(request)
    assert pruned.n_nonneg < full.n_nonneg
    assert sol.status == ref.status == "optimal"
    assert sol.objective == pytest.approx(ref.objective, rel=1e-6)
    mo, t_max = params.motor, params.motor.torque_max
    slack = 0.0 if sol.slack is None else sol.slack * t_max
    tangent_at = request.tangent_at
    factors = wheel_speed_factors(grid.curvature, params.aircraft)
    for torque, factor in zip((sol.torque_l, sol.torque_r), factors):
        assert np.all(np.abs(torque) <= t_max + slack + 1e-6 * t_max)
        if tangent_at is None:
            c0, k = t_max + mo.power_slope * mo.power_knee, mo.power_slope
        else:
            c0, k = problem.power_tangent(tangent_at, factor, params,
                                          rest_nodes(grid, params.planner))
        cap = c0 - k * sol.b
        for end in (cap[:-1], cap[1:]):
            assert np.all(np.abs(torque) <= end + slack + 1e-6 * t_max)
