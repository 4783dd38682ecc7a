"""Value checks on small routes, fast enough for mutation testing (`make mutation` runs this
file with test_geometry and test_smoothing); part of `make test` too.

Every expected value comes from outside the planner: TOPP-RA and IPOPT on the same grid,
the paper's equations re-written in test/paper_model.py, or closed forms.
"""

import numpy as np
import paper_model
import pytest
from conftest import PAPER
from ipopt_oracle import ipopt_plan
from toppra_oracle import toppra_time

from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.route.load import RouteInput
from taxi_planner.route.reference import ReferenceRoute

# the reference route's first straight-turn-straight at half length: 1,435 m, 311 points
SHORT = ReferenceRoute(straights=(423.0, 480.5), radii=(300.0,), angles_deg=(90.0,))
LINE = PAPER.replace("planner", power_model="line")
HEAT = 5.0e9  # N^2 m^2 s per motor: binds on SHORT (T uses 9.1e9, C 7.0e9)


@pytest.fixture(scope="module")
def short_route():
    x, y = SHORT.points()
    return RouteInput(x, y, "short")


@pytest.fixture(scope="module")
def short_plans(short_route):
    setups = {"T": (1.0, None), "C": (0.0, None), "HC": (0.0, HEAT)}
    return {k: plan_route(short_route, LINE.replace("planner", epsilon=e, heat_limit=h))
            for k, (e, h) in setups.items()}


def check_recomputed(plan, residuals):
    """Time, fuel, bounds and the boundary speeds from the returned arrays alone: node speeds,
    efforts held over each interval (the last entry repeats the last interval's)."""
    p, g, s = plan.params, plan.grid, plan.summary
    ac, mo, apu = p.aircraft, p.motor, p.apu
    b = plan.v**2
    dt = paper_model.interval_times(g.s, b)
    assert s["travel_time_s"] == pytest.approx(dt.sum(), rel=1e-9)
    np.testing.assert_allclose(np.diff(plan.t), dt, rtol=1e-9)
    tl, tr = plan.torque_left[:-1], plan.torque_right[:-1]
    np.testing.assert_array_equal(plan.torque_left[-1], tl[-1])
    # fuel (14) integrated in time (the mean speed over an interval is ds / dt) against the
    # summary's eq. (32)
    pw = np.maximum(tl, 0) + np.maximum(tr, 0)
    flow = apu.idle_fuel_flow + apu.fuel_per_watt * pw * (g.ds / dt) / ac.wheel_radius
    assert s["fuel_kg"] == pytest.approx(np.sum(dt * flow), rel=1e-9)
    np.testing.assert_allclose(plan.fuel_flow[:-1], flow, rtol=1e-12)
    # powers (12) per wheel with the wheel speeds (1 -/+ a kappa) v / R_R: the larger |P| of
    # the interval's two ends
    ends = [paper_model.wheel_powers(tl, tr, plan.v[k], g.curvature[k], p)
            for k in (slice(None, -1), slice(1, None))]
    for mine, (e0, e1) in zip((plan.power_left[:-1], plan.power_right[:-1]), zip(*ends)):
        np.testing.assert_allclose(np.abs(mine), np.maximum(np.abs(e0), np.abs(e1)),
                                   rtol=1e-12, atol=1e-6)
    assert s["fuel_idle_kg"] == pytest.approx(apu.idle_fuel_flow * dt.sum(), rel=1e-9)
    drive = apu.fuel_per_watt / ac.wheel_radius * np.sum(g.ds * pw)
    assert s["fuel_drive_kg"] == pytest.approx(drive, rel=1e-9)
    # eq. (18): the held acceleration takes each interval from v_i to v_i+1
    np.testing.assert_allclose(np.diff(b), 2 * g.ds * plan.a[:-1],
                               atol=1e-6 * g.speed_limit.max() ** 2)
    weight = ac.mass * ac.gravity
    assert np.abs(residuals[:2]).max() < 1e-4 * weight
    assert np.abs(residuals[2]).max() < 1e-4 * weight * ac.nose_gear_x
    tol = 1 + 1e-5
    assert np.abs(plan.torque_left).max() <= mo.torque_max * tol
    assert np.abs(plan.torque_right).max() <= mo.torque_max * tol
    assert np.abs(plan.nose_gear_force).max() <= ac.nose_force_max * tol
    assert np.all(plan.v <= g.speed_limit * tol)
    assert plan.v[0] == pytest.approx(p.planner.start_speed, rel=1e-6)
    assert plan.v[-1] == pytest.approx(p.planner.end_speed, rel=1e-6)
    # heat (29) and temperature (13) from the held torques
    for side, torque, temp in (("left", tl, plan.temperature_left),
                               ("right", tr, plan.temperature_right)):
        assert s[f"heat_{side}"] == pytest.approx(np.sum(dt * torque**2), rel=1e-9)
        theta = np.full(torque.size + 1, mo.ambient_temperature)
        for i, h in enumerate(dt):
            decay = np.exp(-mo.cooling_coefficient * h)
            theta[i + 1] = (mo.ambient_temperature + (theta[i] - mo.ambient_temperature) * decay
                            + mo.heat_coefficient * torque[i] ** 2 * (1 - decay)
                            / mo.cooling_coefficient)
        np.testing.assert_allclose(temp, theta, rtol=1e-9)


def midpoint_data(plan):
    """(kappa, kappa', a, b) at the interval midpoints, from the grid and the node speeds."""
    g, b = plan.grid, plan.v**2
    return (0.5 * (g.curvature[:-1] + g.curvature[1:]), np.diff(g.curvature) / g.ds,
            np.diff(b) / (2 * g.ds), 0.5 * (b[:-1] + b[1:]))


def paper_residuals(plan):
    kappa, kappa_rate, a, b = midpoint_data(plan)
    e = paper_model.efforts(kappa, kappa_rate, plan.params).at(a, b)
    rr = plan.params.aircraft.wheel_radius
    return np.stack([(e[:, 0] - plan.torque_left[:-1]) / rr,
                     e[:, 2] - plan.nose_gear_force[:-1],
                     (e[:, 1] - plan.torque_right[:-1]) / rr * plan.params.aircraft.nose_gear_x])


@pytest.mark.parametrize("name", ["T", "C", "HC"])
def test_short_route_recomputed(short_plans, name):
    plan = short_plans[name]
    check_recomputed(plan, paper_residuals(plan))
    # power line (28) on both signs, as in (33)
    mo = plan.params.motor
    line = paper_model.power_line(plan.v**2, plan.params)
    line = np.minimum(line[:-1], line[1:])  # a held torque meets both ends' speeds
    assert np.all(np.abs(plan.torque_left[:-1]) <= line + 1e-5 * mo.torque_max)
    assert np.all(np.abs(plan.torque_right[:-1]) <= line + 1e-5 * mo.torque_max)


def test_short_route_time_optimal_matches_toppra(short_route, short_plans):
    """TOPP-RA checks its constraints at the grid nodes; the planner holds each torque over
    its interval within the power line at both ends' speeds, which is exact for the held
    torque but costs time where the line binds on long intervals: the planner is slower by a
    first-order grid error (observed +4.0e-3 at the 20 m straights, +2.2e-3 at 10 m, +1.2e-3
    at 5 m, while TOPP-RA's time moves by 1e-4) and never faster."""
    plan = short_plans["T"]
    t_toppra, _ = toppra_time(plan.grid, plan.params)
    gap = plan.summary["travel_time_s"] / t_toppra - 1
    assert 0 < gap < 5e-3
    fine = plan_route(short_route, plan.params.replace("planner", ds_straight=10.0))
    t_fine, _ = toppra_time(fine.grid, fine.params)
    gap_fine = fine.summary["travel_time_s"] / t_fine - 1
    assert 0 < gap_fine < 0.65 * gap  # halves with the grid step: a grid error
    assert t_fine == pytest.approx(t_toppra, rel=5e-4)
    # the line is active on the straights: full power line or full torque is used
    mo = plan.params.motor
    line = paper_model.power_line(plan.v**2, plan.params)
    line = np.minimum(np.minimum(line[:-1], line[1:]), mo.torque_max)
    assert np.max(np.abs(plan.torque_left[:-1]) / line) > 0.999


@pytest.mark.parametrize("name", ["C", "HC"])
def test_short_route_matches_ipopt(short_plans, name):
    plan = short_plans[name]
    g = plan.grid
    oracle = ipopt_plan(g.s, g.curvature, g.speed_limit, plan.params,
                        plan.epsilon, plan.heat_limit)
    assert oracle["status"] == "Solve_Succeeded"
    mine = paper_model.objective(g.s, plan.v**2, plan.torque_left[:-1],
                                 plan.torque_right[:-1], plan.params, plan.epsilon)
    assert mine["objective"] <= oracle["objective"] * (1 + 1e-4)
    assert mine["objective"] == pytest.approx(oracle["objective"], rel=1e-4)
    # the optimum is flat in the objective, not in the profile: the speeds agree to 4 mm/s
    # (C) and 0.4 mm/s (HC) where a 5 % error in the idle weight moves them by 0.17 m/s
    dv = np.abs(plan.v - np.sqrt(oracle["b"]))
    assert dv.max() < 0.02 and np.sqrt(np.mean(dv**2)) < 2e-3
    if plan.heat_limit is not None:
        heat = max(mine["heat_left"], mine["heat_right"])
        assert plan.heat_limit * (1 - 1e-3) <= heat <= plan.heat_limit * (1 + 1e-4)  # binds


def test_short_route_pareto_and_heat(short_plans):
    """T is fastest, C least fuel; the heat limit costs fuel and time against C."""
    t, c, hc = (short_plans[k].summary for k in ("T", "C", "HC"))
    assert t["travel_time_s"] < c["travel_time_s"] < hc["travel_time_s"]
    assert c["fuel_kg"] < t["fuel_kg"] and c["fuel_kg"] < hc["fuel_kg"]
    assert t["heat_left"] > HEAT * 1.2


def test_exact_power_model_on_short_route(short_route, short_plans):
    """Eq. (12) with the true wheel speeds holds and is used; the line is optimistic."""
    plan = plan_route(short_route, PAPER.replace("planner", epsilon=1.0))
    p = plan.params
    check_recomputed(plan, paper_residuals(plan))
    g = plan.grid
    peak = max(np.abs(pw).max() for k in (slice(None, -1), slice(1, None))
               for pw in paper_model.wheel_powers(plan.torque_left[:-1], plan.torque_right[:-1],
                                                  plan.v[k], g.curvature[k], p))
    assert peak <= p.motor.power_max * (1 + 1e-4)
    assert peak > 0.99 * p.motor.power_max
    assert plan.summary["max_motor_power_w"] == pytest.approx(peak, rel=1e-9)
    assert plan.summary["travel_time_s"] > short_plans["T"].summary["travel_time_s"]


@pytest.fixture(scope="module")
def corner_plan():
    """The default models (sideslip cornering, exact power) on a 90 degree polyline corner."""
    route = RouteInput(np.array([0.0, 250.0, 250.0]), np.array([0.0, 0.0, 250.0]), "corner")
    return plan_route(route, Params())


def test_sideslip_corner_plan_holds_the_paper_equations(corner_plan):
    plan = corner_plan
    p, g, sl = plan.params, plan.grid, plan.slip
    kappa, kappa_rate, a, b = midpoint_data(plan)
    res = paper_model.sideslip_residuals(a, b, plan.torque_left[:-1], plan.torque_right[:-1],
                                         plan.nose_gear_force[:-1], kappa, kappa_rate,
                                         sl.beta, sl.dbeta, sl.ddbeta, p)
    check_recomputed(plan, res)
    # beta, beta' and beta'' on the intervals come from the node sideslip: the mean, the
    # interval's slope, the difference of the neighbouring slopes over their midpoints' gap
    beta, mid = plan.sideslip, 0.5 * (g.s[:-1] + g.s[1:])
    slope = np.diff(beta) / g.ds
    np.testing.assert_allclose(sl.beta, 0.5 * (beta[:-1] + beta[1:]), atol=1e-12)
    np.testing.assert_allclose(sl.dbeta, slope, atol=1e-9)
    np.testing.assert_allclose(sl.ddbeta[1:-1], (slope[2:] - slope[:-2]) / (mid[2:] - mid[:-2]),
                               atol=1e-9)
    peak = max(np.abs(pw).max() for k in (slice(None, -1), slice(1, None))
               for pw in paper_model.wheel_powers(plan.torque_left[:-1], plan.torque_right[:-1],
                                                  plan.v[k], g.curvature[k], p))
    assert peak <= p.motor.power_max * (1 + 1e-4)
    # the corner is a real one: tight, driven with differential torque and sideslip
    turn = np.abs(kappa) > 1 / 30
    assert turn.sum() > 5
    assert plan.v[np.abs(g.curvature) > 1 / 30].max() <= p.planner.speed_limit_turn_90 * (1 + 1e-6)
    assert np.abs(plan.torque_right - plan.torque_left)[:-1][turn].max() > 500.0
    assert np.abs(sl.beta).max() > 0.01
    # steering from the linear nose tyre, eq. (4): F_yf = c_f (delta - phi) cos(delta)
    ac = p.aircraft
    rho = kappa - sl.dbeta
    phi = np.arctan((np.sin(sl.beta) + ac.nose_gear_x * rho) / np.cos(sl.beta))
    delta = plan.steering_angle[:-1]
    np.testing.assert_allclose(ac.nose_cornering_stiffness * (delta - phi) * np.cos(delta),
                               plan.nose_gear_force[:-1], atol=1e-6)
    assert plan.v.max() > 1.4 * p.planner.speed_limit_turn_90  # faster away from the turn


def test_effort_map_evaluates_the_paper_equations(short_plans):
    """The planner's EffortMap (used by compare-track and the diagnosis) gives the paper's
    efforts at any (a, b), not only at the solver's answer."""
    from taxi_planner.model import vehicle

    g, p = short_plans["C"].grid, short_plans["C"].params
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-0.5, 0.5, g.n_points), rng.uniform(0.01, 200.0, g.n_points)
    mine = vehicle.effort_map(g.curvature, g.curvature_rate,
                              vehicle.Sideslip.zero(g.n_points), p.aircraft).efforts(a, b)
    paper = paper_model.efforts(g.curvature, g.curvature_rate, p).at(a, b)
    np.testing.assert_allclose(mine, paper, rtol=1e-9, atol=1e-6)


def test_power_limited_torque_is_eq_12():
    """The torque eq. (12) allows the faster (outer) wheel: |T| (1 + a |kappa|) v / R_R =
    P_max, used by the first sideslip guess and the infeasibility diagnosis."""
    from taxi_planner.model import vehicle

    p = Params()
    ac, mo = p.aircraft, p.motor
    b = np.array([4.0, 25.0, 100.0, 225.0])
    kappa = np.array([0.0, 0.01, -0.05, 0.002])
    torque = vehicle.power_torque_limit(b, kappa, ac, mo)
    outer = 1 + ac.half_track * np.abs(kappa)
    np.testing.assert_allclose(torque * outer * np.sqrt(b) / ac.wheel_radius, mo.power_max,
                               rtol=1e-12)


def test_one_convex_solve_only_without_limits(short_route, short_plans):
    """The paper's model with the power line (28) and no flyability limit is one convex
    solve; each flyability limit alone makes it the sequential loop (at least two solves:
    its stopping test compares two objectives), as does each linearised model alone."""
    assert [short_plans[k].summary["iterations"] for k in ("T", "C", "HC")] == [1, 1, 1]
    default = Params()
    for section, key, value in (("planner", "thermal_limit", "temperature"),
                                ("planner", "jerk_max", default.planner.jerk_max),
                                ("aircraft", "steering_angle_max",
                                 default.aircraft.steering_angle_max),
                                ("aircraft", "steering_rate_max",
                                 default.aircraft.steering_rate_max)):
        plan = plan_route(short_route, LINE.replace(section, **{key: value}).replace(
            "planner", epsilon=1.0))
        assert plan.summary["iterations"] >= 2, key
    # the models that are linearised: the sideslip and the exact power (12), each alone
    assert not LINE.sequential
    for key, value in (("cornering_model", "sideslip"), ("power_model", "exact")):
        assert LINE.replace("planner", **{key: value}).sequential, key


def test_the_power_line_with_an_inactive_limit_is_the_one_solve_plan():
    """The power line (28) with the temperature limit on, on a 1.5 km straight where the
    motors stay cool: the sequential loop's plan is the paper's one-solve plan (the line is
    never replaced by the exact power's tangents)."""
    route = RouteInput(np.array([0.0, 1500.0]), np.zeros(2), "straight")
    for epsilon in (0.0, 1.0):
        one = plan_route(route, LINE.replace("planner", epsilon=epsilon))
        loop = plan_route(route, LINE.replace("planner", epsilon=epsilon,
                                              thermal_limit="temperature"))
        assert one.summary["iterations"] == 1 and loop.summary["iterations"] >= 2
        for key in ("travel_time_s", "fuel_kg"):
            assert loop.summary[key] == pytest.approx(one.summary[key], rel=1e-6), key


def test_a_route_of_one_interval_plans():
    """A straight of 20 m is one grid interval: with 0.1 m/s at both ends the speed stays
    0.1 m/s (200 s), and every flyability limit of the default models is checked on it
    although there is no step between intervals for a rate (empty arrays)."""
    plan = plan_route(RouteInput(np.array([0.0, 20.0]), np.zeros(2), "one interval"), Params())
    pl = plan.params.planner
    assert plan.grid.n_points == 2 and pl.start_speed == pl.end_speed == 0.1
    assert plan.t[-1] == pytest.approx(200.0, rel=1e-6)
    np.testing.assert_allclose(plan.v, 0.1, rtol=1e-6)
    assert plan.summary["max_jerk_mps3"] == 0.0
    assert plan.summary["max_steering_rate_deg_s"] == 0.0
    assert np.all(plan.steering_rate == 0.0)
