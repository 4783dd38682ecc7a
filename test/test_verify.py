"""plan.verify, the independent check of every solver answer, on wrong answers.

Two real answers on the short route (test_small_routes.SHORT) are caught on their way
through plan_route: the paper's model with the power line (28) and a binding heat budget,
and the default models (exact power (12), sideslip, the temperature, steering and jerk
limits). Each passes verify as solved; each test below changes one quantity of the plan, of
the solver's answer or of the grid just beyond its tolerance, and verify must name it (and,
for the tolerance bands, one just inside it, which verify must pass). The last tests run
_post_process on the solved answers, changed, for the summary it reports.
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from conftest import PAPER
from test_small_routes import HEAT, SHORT

from taxi_planner.errors import VerificationError
from taxi_planner.model.flyability import step_rates
from taxi_planner.params import Params
from taxi_planner.plan import route as plan_pipeline
from taxi_planner.plan import verify as plan_verify
from taxi_planner.route.load import RouteInput


@pytest.fixture(scope="module")
def answers():
    """{"line": (plan, solution), "full": (plan, solution)}, as verify saw them."""
    x, y = SHORT.points()
    route = RouteInput(x, y, "short")
    seen = []

    def spy(plan, sol, start_acceleration=None):
        seen.append((plan, sol))
        return verify(plan, sol, start_acceleration)

    verify = plan_verify.verify
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plan_pipeline, "verify", spy)
        line = plan_pipeline.plan_route(route, PAPER.replace(
            "planner", power_model="line", epsilon=0.0, heat_limit=HEAT))
        full = plan_pipeline.plan_route(route, Params())
    return {"line": seen[0], "full": seen[-1], "plans": (line, full)}


def changed(plan, **arrays):
    """A copy of plan with some arrays replaced by copies changed in place by functions."""
    out = dataclasses.replace(plan, summary=dict(plan.summary))
    for key, change in arrays.items():
        value = getattr(plan, key).copy()
        change(value)
        setattr(out, key, value)
    return out


def refused(plan, sol, match, start_acceleration=None):
    with pytest.raises(VerificationError, match=match):
        plan_verify.verify(plan, sol, start_acceleration)


@pytest.mark.parametrize("which", ["line", "full"])
def test_the_solved_answers_pass(answers, which):
    plan, sol = answers[which]
    assert plan is answers["plans"][0 if which == "line" else 1]
    plan_verify.verify(plan, sol)
    # both at the nose-gear bound (the paper model's at an interval's end speed), the default
    # one at the torque bound (11) as well: a tighter check would refuse them
    mo, ac = plan.params.motor, plan.params.aircraft
    assert np.abs(plan_verify.bounded_nose_forces(plan)).max() == pytest.approx(
        ac.nose_force_max, rel=1e-4)
    if which == "full":
        tq = np.maximum(np.abs(plan.torque_left), np.abs(plan.torque_right))
        assert tq.max() == pytest.approx(mo.torque_max, rel=1e-4)


def test_time_fuel_and_heat_against_the_solvers(answers):
    plan, sol = answers["line"]
    refused(plan, dataclasses.replace(sol, travel_time=sol.travel_time * (1 + 1e-3)),
            r"time [\d.]+ s vs solver")
    refused(plan, dataclasses.replace(sol, travel_time=sol.travel_time * (1 - 1e-3)),
            r"time [\d.]+ s vs solver")
    refused(plan, dataclasses.replace(sol, drive_fuel=sol.drive_fuel * 1.01), "drive fuel")
    refused(plan, dataclasses.replace(sol, drive_fuel=sol.drive_fuel * 0.99), "drive fuel")
    # the plan's heat above the solver's epigraph value (left, then right alone)
    h_l, h_r = sol.heat
    refused(plan, dataclasses.replace(sol, heat=(h_l * 0.99, h_r)), "heat left .* vs solver")
    refused(plan, dataclasses.replace(sol, heat=(h_l, h_r * 0.99)), "heat right .* vs solver")
    plan_verify.verify(plan, dataclasses.replace(sol, heat=(h_l * 1.01, h_r * 1.01)))
    # the budget itself
    over = dataclasses.replace(plan, heat_limit=plan.summary["heat_left"] / 1.01)
    refused(over, sol, "heat left .* exceeds limit")
    over = dataclasses.replace(plan, heat_limit=plan.summary["heat_right"] / 1.01)
    refused(over, sol, "exceeds limit")


@pytest.mark.parametrize("which", ["line", "full"])
def test_equations_of_motion(answers, which):
    plan, sol = answers[which]
    m_g = plan.params.aircraft.mass * plan.params.aircraft.gravity
    tol = plan_verify.RESIDUAL_TOL[plan.cornering_model] * m_g
    r_r = plan.params.aircraft.wheel_radius
    j = plan.grid.n_points // 3

    def more_torque(x):
        x[j] += 10 * tol * r_r

    refused(changed(plan, torque_left=more_torque, torque_right=more_torque), sol,
            r"eq\. \(23\) residual")

    def more_force(x):
        x[j] += 10 * tol

    refused(changed(plan, nose_gear_force=more_force), sol, r"eq\. \(24\) residual")
    refused(changed(plan, nose_gear_force=more_force), sol, r"eq\. \(25\) residual")

    def faster(v):
        v[j] += 0.01

    refused(changed(plan, v=faster), sol, r"eq\. \(18\) residual")


def test_bounds(answers):
    plan, sol = answers["line"]
    mo, ac = plan.params.motor, plan.params.aircraft
    line = mo.torque_max - mo.power_slope * (plan.v**2 - mo.power_knee)
    below = np.minimum(line[:-1], line[1:])
    j = int(np.argmin(below))  # the fastest interval: the line (28) far below T_max
    assert below[j] < 0.95 * mo.torque_max

    def over_the_line(x):
        x[j] = below[j] + 20 * plan_verify.BOUND_TOL * mo.torque_max

    refused(changed(plan, torque_right=over_the_line), sol, r"power line \(28\) violated")

    def over_t_max(x):
        x[j] = -mo.torque_max * (1 + 20 * plan_verify.BOUND_TOL)

    refused(changed(plan, torque_left=over_t_max), sol, r"torque bound \(11\) violated")

    def over_f_max(x):
        x[j] = ac.nose_force_max * (1 + 20 * plan_verify.BOUND_TOL)

    refused(changed(plan, nose_gear_force=over_f_max), sol, "nose-gear force bound violated")
    k = int(np.argmax(plan.v))
    limit = plan.grid.speed_limit.copy()
    limit[k] = plan.v[k] * (1 - 20 * plan_verify.BOUND_TOL)
    refused(dataclasses.replace(plan, grid=dataclasses.replace(plan.grid, speed_limit=limit)),
            sol, r"speed limit \(34\) violated")
    # the exact power (12), on the plan that plans with it
    plan, sol = answers["full"]

    def over_p_max(x):
        x[j] = -plan.params.motor.power_max * (1 + 1e-3)

    refused(changed(plan, power_right=over_p_max), sol, r"power bound \(12\) violated")


def test_flyability_limits(answers):
    plan, sol = answers["full"]
    mo, ac, pl = plan.params.motor, plan.params.aircraft, plan.params.planner
    j = plan.grid.n_points // 2
    rise = mo.temperature_max - mo.ambient_temperature

    def hot(x):
        x[j] = mo.temperature_max + 3 * plan_verify.LIMIT_TOL * rise

    refused(changed(plan, temperature_right=hot), sol, "motor temperature")
    refused(changed(plan, temperature_left=hot), sol, "motor temperature")

    def steer(x):
        x[j] = -ac.steering_angle_max * (1 + 3 * plan_verify.LIMIT_TOL)

    refused(changed(plan, steering_angle=steer), sol, "steering angle")
    # a step of the steering angle between two intervals, within the angle's bound
    dt = np.diff(plan.t)
    step = 3 * ac.steering_rate_max * 0.5 * (dt[j - 1] + dt[j])

    def steer_step(x):
        x[j] = x[j - 1] + step

    assert abs(plan.steering_angle[j - 1] + step) < ac.steering_angle_max
    refused(changed(plan, steering_angle=steer_step), sol, "steering rate")

    def jolt(a):
        a[j] = a[j - 1] + 3 * pl.jerk_max * 0.5 * (dt[j - 1] + dt[j])

    refused(changed(plan, a=jolt), sol, "jerk")
    # the start state's acceleration, held within the jerk limit on the first interval
    first = pl.jerk_max * (plan.t[1] - plan.t[0]) / 2
    plan_verify.verify(plan, sol, float(plan.a[0]) + 0.9 * first)
    refused(plan, sol, "first acceleration", float(plan.a[0]) + 1.1 * first)
    refused(plan, sol, "first acceleration", float(plan.a[0]) - 1.1 * first)
    # inside the verification tolerance past the bound: accepted, as every limit is
    plan_verify.verify(plan, sol, float(plan.a[0]) + first * (1 + plan_verify.LIMIT_TOL / 2))
    # the first interval's acceleration is the one held to the start's, not the second's
    start = float(plan.a[0]) + 1.1 * first

    def second_as_start(a):
        a[1] = start

    refused(changed(plan, a=second_as_start), sol, "first acceleration", start)


def test_deadlines_and_stops(answers):
    plan, sol = answers["line"]
    g = plan.grid
    deadline = np.full(g.n_points, np.nan)
    k = g.n_points // 2
    deadline[k] = plan.t[k] * (1 + 1e-5)  # met (within REL_TOL: 1e-4)
    plan_verify.verify(dataclasses.replace(plan, grid=dataclasses.replace(g, deadline=deadline)),
                       sol)
    deadline[k] = plan.t[k] * (1 - 1e-3)
    refused(dataclasses.replace(plan, grid=dataclasses.replace(g, deadline=deadline)), sol,
            r"arrival [\d.]+ s at s = .* after its deadline")
    # a hold-short stop where the solver's speed is not zero
    dwell = np.zeros(g.n_points)
    dwell[k] = 1.0
    assert sol.b[k] > 1.0
    stop = dataclasses.replace(plan, grid=dataclasses.replace(g, dwell=dwell),
                               t=plan.t + np.where(np.arange(g.n_points) > k, 1.0, 0.0))
    refused(stop, sol, "not zero at a hold-short stop")


def test_tolerance_bands_of_the_checks(answers):
    """Each check's tolerance, from both sides: a change inside it passes, one a few times
    past it is refused (the drive fuel's 1e-3 and its absolute floor, the heat's 1e-3, the
    stop's and eq. (18)'s 1e-6 v_max^2, the speed limit's BOUND_TOL)."""
    plan, sol = answers["line"]
    g = plan.grid
    plan_verify.verify(plan, dataclasses.replace(sol, drive_fuel=sol.drive_fuel * (1 + 5e-4)))
    # a plan that hardly drives: 5e-7 against 1e-6 kg is 50 % apart, within the 1e-6 kg floor
    coast = dataclasses.replace(plan, summary={**plan.summary, "fuel_drive_kg": 5e-7})
    plan_verify.verify(coast, dataclasses.replace(sol, drive_fuel=1e-6))
    refused(coast, dataclasses.replace(sol, drive_fuel=2e-6), "drive fuel")
    # the plan's heat above the solver's epigraph value, but within 1e-3 of it
    h_l, h_r = sol.heat
    mine = (plan.summary["heat_left"], plan.summary["heat_right"])
    plan_verify.verify(plan, dataclasses.replace(
        sol, heat=(mine[0] * (1 - 5e-4), mine[1] * (1 - 5e-4))))
    # the solver's speed at a hold-short stop: 1e-6 v_max^2 (2.4e-4 m^2/s^2 here)
    tol = 1e-6 * g.speed_limit.max() ** 2
    assert 10 < g.speed_limit.max() < 20
    k = g.n_points // 2
    dwell = np.zeros(g.n_points)
    dwell[k] = 1.0
    stop = dataclasses.replace(plan, grid=dataclasses.replace(g, dwell=dwell),
                               t=plan.t + np.where(np.arange(g.n_points) > k, 1.0, 0.0))

    def at_stop(b):
        out = sol.b.copy()
        out[k] = b
        return dataclasses.replace(sol, b=out)

    plan_verify.verify(stop, at_stop(0.5 * tol))
    refused(stop, at_stop(2 * tol), "not zero at a hold-short stop")
    # the speed limit: BOUND_TOL relative
    j = int(np.argmax(plan.v))
    limit = g.speed_limit.copy()
    limit[j] = plan.v[j] / (1 + 0.5 * plan_verify.BOUND_TOL)
    plan_verify.verify(dataclasses.replace(plan, grid=dataclasses.replace(g, speed_limit=limit)),
                       sol)
    # eq. (18), on the sideslip plan (its residual tolerance of eqs. (23)-(25) is looser than
    # the paper model's, which a change of v^2 at a straight node stays well inside)
    plan, sol = answers["full"]
    g = plan.grid
    tol = 1e-6 * g.speed_limit.max() ** 2
    inner = np.arange(1, g.n_points - 1)
    j = int(inner[np.argmin(np.abs(g.curvature[inner]))])
    assert plan.v[j] > 1.0

    def faster_by(db):
        def change(v):
            v[j] = np.sqrt(v[j] ** 2 + db)
        return change

    plan_verify.verify(changed(plan, v=faster_by(0.5 * tol)), sol)
    refused(changed(plan, v=faster_by(2 * tol)), sol, r"eq\. \(18\) residual")


def test_missed_deadline_named(answers):
    """Of two deadlines the message names the one missed (the later by more, if both)."""
    plan, sol = answers["line"]
    g = plan.grid
    k1, k2 = g.n_points // 3, 2 * g.n_points // 3

    def named(late, other_ok):
        deadline = np.full(g.n_points, np.nan)
        deadline[late] = plan.t[late] * (1 - 1e-3)
        other = k2 if late == k1 else k1
        deadline[other] = plan.t[other] * (1 + 1e-3 if other_ok else 1 - 1e-3)
        refused(dataclasses.replace(plan, grid=dataclasses.replace(g, deadline=deadline)), sol,
                re.escape(f"arrival {plan.t[late]:.3f} s at s = {g.s[late]:,.1f} m after its "
                          f"deadline {deadline[late]:.3f} s"))

    named(k1, other_ok=True)
    named(k2, other_ok=True)
    named(k2, other_ok=False)  # both late: k2 by 1e-3 of a later arrival


def test_power_line_at_the_faster_end(answers):
    """A held torque meets the line (28) at both ends of its interval: on a braking interval
    the faster end is the first."""
    plan, sol = answers["line"]
    mo = plan.params.motor
    line = mo.torque_max - mo.power_slope * (plan.v**2 - mo.power_knee)
    gap = np.where(line[:-1] < 0.95 * mo.torque_max, line[1:] - line[:-1], -np.inf)
    j = int(np.argmax(gap))  # a braking interval whose start is well below its end
    assert gap[j] > 100 * plan_verify.BOUND_TOL * mo.torque_max

    def over_the_start(x):
        x[j] = -(line[j] + 20 * plan_verify.BOUND_TOL * mo.torque_max)

    refused(changed(plan, torque_left=over_the_start), sol, r"power line \(28\) violated")


def test_rates_across_a_stop_use_the_driving_times(answers):
    """The steering rate and the jerk are the steps over the intervals' driving times, as the
    planner bounds them; a dwell at the node between them does not spread the step."""
    plan, sol = answers["full"]
    g, ac = plan.grid, plan.params.aircraft
    k = g.n_points // 2
    dwell = np.zeros(g.n_points)
    dwell[k] = 1000.0
    b = sol.b.copy()
    b[k] = 0.0
    sol = dataclasses.replace(sol, b=b)
    stop = dataclasses.replace(plan, grid=dataclasses.replace(g, dwell=dwell),
                               t=plan.t + np.where(np.arange(g.n_points) > k, 1000.0, 0.0))
    dt = np.diff(plan.t)
    step = 3 * ac.steering_rate_max * 0.5 * (dt[k - 1] + dt[k])
    assert step < 0.5 * ac.steering_angle_max

    def steer_step(x):
        x[k] = x[k - 1] + np.copysign(step, -x[k - 1])

    refused(changed(stop, steering_angle=steer_step), sol, "steering rate")


def test_summary_of_the_plan_arrays(answers):
    """The summary's maxima and the steering rate from the plan's own arrays, with the keys
    of the plan JSON (README: summary)."""
    for plan, _ in (answers["line"], answers["full"]):
        s = plan.summary
        dt = np.diff(plan.t)
        rate = step_rates(plan.held("steering_angle"), dt)
        np.testing.assert_allclose(plan.steering_rate, np.concatenate([[0.0], rate, [0.0]]),
                                   rtol=1e-12, atol=0)
        assert s["max_steering_rate_deg_s"] == pytest.approx(np.rad2deg(np.abs(rate).max()))
        assert s["max_steering_angle_deg"] == pytest.approx(
            np.rad2deg(np.abs(plan.steering_angle).max()))
        assert s["max_jerk_mps3"] == pytest.approx(
            np.abs(step_rates(plan.held("a"), dt)).max())
        assert s["reversals"] == {"nose_gear_force": 0, "differential_torque": 0}
        assert s["max_jerk_mps3"] > 0 and s["max_steering_angle_deg"] > 1.0
    # the paper's model has no sideslip variable: the plan's sideslip is zero, not missing
    line, full = answers["plans"]
    assert line.cornering_model == "paper"
    np.testing.assert_array_equal(line.sideslip, np.zeros(line.grid.n_points))
    assert np.abs(full.sideslip).max() > 1e-4


def test_post_process_reports_reversals_dwell_and_waiting(answers):
    """_post_process on the solved answer, changed: which signal's reversals each count is,
    the stops' dwell, and the APU fuel of waiting for a slot (epsilon < 1 only)."""
    plan, sol = answers["full"]
    g, params = plan.grid, plan.params
    again = plan_verify.post_process(g, params, plan.slip, sol)
    np.testing.assert_array_equal(again.v, plan.v)
    j = g.n_points // 2
    zig = np.zeros(g.n_points - 1)
    zig[j] = 1.0  # a step up and back at interval j: one reversal

    def counts(**changes):
        return plan_verify.post_process(g, params, plan.slip, dataclasses.replace(
            sol, **changes)).summary["reversals"]

    bump = 0.3 * params.motor.torque_max * zig
    assert counts(torque_l=sol.torque_l - bump, torque_r=sol.torque_r + bump) == {
        "nose_gear_force": 0, "differential_torque": 1}
    assert counts(torque_l=sol.torque_l + bump, torque_r=sol.torque_r + bump) == {
        "nose_gear_force": 0, "differential_torque": 0}  # the mean torque's own reversal
    assert counts(nose_force=sol.nose_force + 0.3 * params.aircraft.nose_force_max * zig) == {
        "nose_gear_force": 1, "differential_torque": 0}
    assert "dwell_total_s" not in again.summary
    dwell = np.zeros(g.n_points)
    dwell[[j, j + 10]] = (20.0, 7.5)
    stops = plan_verify.post_process(dataclasses.replace(g, dwell=dwell), params, plan.slip,
                                      sol).summary
    assert stops["dwell_total_s"] == 27.5
    # a slot at the end, 30 s after the arrival
    deadline = np.full(g.n_points, np.nan)
    deadline[-1] = plan.t[-1] + 30.0
    slot = dataclasses.replace(g, deadline=deadline)
    assert params.planner.epsilon < 1
    waiting = plan_verify.post_process(slot, params, plan.slip, sol).summary
    assert waiting["deadline_slack_s"] == [pytest.approx(30.0)]
    assert waiting["idle_fuel_waiting_kg"] == pytest.approx(params.apu.idle_fuel_flow * 30.0)
    assert waiting["idle_fuel_waiting_kg"] > 0
    time_optimal = params.replace("planner", epsilon=1.0)
    summary = plan_verify.post_process(slot, time_optimal, plan.slip, sol).summary
    assert summary["deadline_slack_s"] == [pytest.approx(30.0)]
    assert "idle_fuel_waiting_kg" not in summary


def test_exact_limits_recompute_the_plans_quantities(answers):
    """exact_limits, on which the sequential loop settles, recomputes from the solver's answer
    the quantities that verify checks in the plan: the motor temperatures by eq. (13), the
    steering angle by eq. (4), the steering rate and the jerk over the interval times, the
    first and last interval (0.1 m/s at either end) included. The plan's node rates are 0 at
    the first and last node."""
    plan, sol = answers["full"]
    q = plan_verify.exact_limits(plan.grid, plan.params, sol, plan.slip)
    dt = np.diff(plan.t)  # no stop on this route: the interval times
    assert plan.v[0] < 1.0 and plan.v[-1] < 1.0
    np.testing.assert_allclose(
        q["temperature"], np.maximum(plan.temperature_left, plan.temperature_right), rtol=1e-9)
    np.testing.assert_allclose(q["steering_angle"], plan.steering_angle[:-1], rtol=1e-12)
    delta = plan.steering_angle[:-1]
    np.testing.assert_allclose(q["steering_rate"], step_rates(delta, dt), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(q["jerk"], step_rates(sol.a, dt), rtol=1e-6, atol=1e-12)
    assert plan.steering_rate[0] == 0.0 and plan.steering_rate[-1] == 0.0
    np.testing.assert_allclose(plan.steering_rate[1:-1], step_rates(delta, dt), rtol=1e-12)


def test_limit_problems_tolerances_and_messages():
    """Each flyability limit is broken only past its tolerance: LIMIT_TOL of the rise over
    ambient for the temperature, of the bound for the steering angle, the steering rate and
    the jerk (in either direction); the message names the limit and its unit."""
    p = Params()
    mo, ac, pl = p.motor, p.aircraft, p.planner
    tol = plan_verify.LIMIT_TOL
    rise = mo.temperature_max - mo.ambient_temperature

    def q(temperature=mo.ambient_temperature, angle=0.0, rate=0.0, jerk=0.0):
        return {"temperature": np.array([mo.ambient_temperature, temperature]),
                "steering_angle": np.array([0.0, angle]), "steering_rate": np.array([rate]),
                "jerk": np.array([-0.5 * jerk, jerk])}

    problems = plan_verify.limit_problems
    bounds = (ac.steering_angle_max, ac.steering_rate_max, pl.jerk_max)
    assert problems(q(), p) == []
    assert problems(q(mo.temperature_max, *bounds), p) == []  # at the limits
    within = 1 + 0.9 * tol
    assert problems(q(mo.temperature_max + 0.9 * tol * rise,
                      *(-b * within for b in bounds)), p) == []
    hot = mo.temperature_max + 1.1 * tol * rise
    assert problems(q(hot), p) == [f"motor temperature {hot:.2f} degC > "
                                f"{mo.temperature_max:g} degC (eq. 13)"]
    assert problems(q(hot), p.replace("planner", thermal_limit="none")) == []
    past = 1 + 1.1 * tol
    for i, (name, unit) in enumerate((("steering angle", "rad"), ("steering rate", "rad/s"),
                                      ("jerk", "m/s^3"))):
        value = [0.0, 0.0, 0.0]
        value[i] = -bounds[i] * past
        (msg,) = problems(q(mo.temperature_max, *value), p)
        assert msg == f"{name} {bounds[i] * past:.4g} {unit} > {bounds[i]:.4g} {unit}"


def test_close_is_relative_and_symmetric():
    """verify's comparison of its recomputed values with the solver's: relative to the larger
    of the two (the same whichever is passed first), at any scale, and two values within
    1e-12 of zero are close."""
    close, rel = plan_verify._close, plan_verify.REL_TOL
    for scale in (1e-6, 1.0, 1e6):
        for a, b in ((scale, scale * (1 + 1.00005 * rel)), (scale, scale * (1 - 0.99995 * rel))):
            assert close(a, b) and close(b, a)
        assert not close(scale, scale * (1 + 1.1 * rel))
        assert not close(scale * (1 + 1.1 * rel), scale)
    assert close(0.0, 0.0) and close(0.0, 1e-20) and close(1e-20, 0.0)
    assert not close(0.0, 1e-9)
