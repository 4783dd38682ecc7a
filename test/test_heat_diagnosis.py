"""A binding heat budget is named as the reason, not a local limit (issue 8, item 6), for the
time and the fuel objective, and also when the solver fails numerically (solver_error)."""

import dataclasses

import pytest

from taxi_planner.apps.cli import main
from taxi_planner.plan import sequential as plan_sequential

KM = "x,y\n0,0\n400,0\n400,300\n700,300\n"


@pytest.fixture()
def km(tmp_path):
    route = tmp_path / "km.csv"
    route.write_text(KM)
    return str(route)


def test_binding_heat_budget_is_the_diagnosis(km, capsys):
    assert main(["plan", km, "--epsilon", "1", "--heat-limit", "1e9"]) == 3
    err = capsys.readouterr().err
    assert "planner.heat_limit = 1e+09" in err and "nose-gear" not in err
    # a tighter budget that still binds (the free plan uses 1.47e10) plans. With the
    # trapezoidal scheme 3e9 ended in 'no self-consistent sideslip' (a nose-gear need of 38 kN
    # at 3.6 m/s on R = 110 m, not a real need); the staggered scheme plans it (issue 7)
    assert main(["plan", km, "--epsilon", "1", "--heat-limit", "3e9"]) == 0
    assert "heat L/R 3e+09 / 3e+09" in capsys.readouterr().out


def test_binding_heat_budget_is_the_diagnosis_for_the_fuel_objective(km, capsys):
    assert main(["plan", km, "--epsilon", "0", "--heat-limit", "1e9"]) == 3
    err = capsys.readouterr().err
    assert "planner.heat_limit = 1e+09" in err and "nose-gear" not in err


@pytest.fixture()
def fuel_solve_fails(monkeypatch):
    """Clarabel's numerical failure on the fuel objective (seen with epsilon = 0 and an
    infeasible heat budget): the planner's solves at epsilon 0 report solver_error; the
    diagnosis's own solves are left alone."""
    real = plan_sequential.solve

    def failing(request):
        sol = real(request)
        return dataclasses.replace(sol, status="solver_error") if request.epsilon == 0 else sol

    monkeypatch.setattr(plan_sequential, "solve", failing)


def test_solver_error_on_an_infeasible_heat_budget_is_diagnosed(tmp_path, capsys,
                                                                fuel_solve_fails):
    route = tmp_path / "line.csv"
    route.write_text("x,y\n0,0\n1000,0\n")
    args = ["plan", str(route), "--epsilon", "0", "--cornering-model", "paper"]
    assert main([*args, "--heat-limit", "1e9"]) == 3
    err = capsys.readouterr().err
    assert "planner.heat_limit = 1e+09" in err and "solver_error" not in err
    # a feasible problem: the failure is numerical, not the route's (verification, exit 4)
    assert main([*args, "--heat-limit", "1e10"]) == 4
    assert "solver_error" in capsys.readouterr().err


def test_slack_diagnosis_names_the_interval_and_the_limit():
    """diagnose_slack (a sideslip plan that still needs to exceed a bound) names the
    interval of the largest slack by its midpoint's s and curvature, and the bound it
    exceeds there with the value needed: placed and quantified from the answer's arrays."""
    import numpy as np

    from taxi_planner.params import Params
    from taxi_planner.route.load import RouteInput
    from taxi_planner.route.prepare import prepare_route
    from taxi_planner.solve.diagnose import diagnose_slack

    params = Params()
    grid = prepare_route(RouteInput(np.array([0.0, 400.0, 400.0, 700.0]),
                                    np.array([0.0, 0.0, 300.0, 300.0]), "km"),
                         params.planner).grid
    m = grid.n_points - 1
    corner = int(np.argmax(np.abs(grid.curvature[:-1] + grid.curvature[1:])))
    straight = int(np.searchsorted(grid.s, 150.0))
    ac, mo = params.aircraft, params.motor
    for i, nose, torque, needle in (
            (corner, 1.4 * ac.nose_force_max, 0.5 * mo.torque_max, "nose-gear force"),
            (straight, 0.0, 1.3 * mo.torque_max, "motor torque")):
        slack = np.zeros(m)
        slack[i], slack[i // 2] = 0.4, 0.1
        sol = dataclasses.make_dataclass("Sol", ["slack", "b", "torque_l", "torque_r",
                                                 "nose_force"])(
            slack, np.full(m + 1, 9.0), np.full(m, 0.2 * mo.torque_max), np.full(m, torque),
            np.where(np.arange(m) == i, nose, 0.0))
        text = diagnose_slack(grid, None, params, sol)
        s_mid = 0.5 * (grid.s[i] + grid.s[i + 1])
        assert f"at s = {s_mid:,.0f} m" in text and needle in text and "at 3.0 m/s" in text
        if i == corner:
            radius = 2 / abs(grid.curvature[i] + grid.curvature[i + 1])
            assert f"turn at s = {s_mid:,.0f} m (R = {radius:,.0f} m)" in text
            assert f"{1.4 * ac.nose_force_max / 1e3:.1f} kN > " in text
        else:
            assert f"straight at s = {s_mid:,.0f} m" in text
            assert f"{1.3 * mo.torque_max / 1e3:.1f} kN m > its limit" in text
