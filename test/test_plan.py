import dataclasses
import re
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import PAPER, watch_solves
from hypothesis import example, given, settings
from hypothesis import strategies as st

from taxi_planner.apps.table2 import HEAT_LIMIT_HT
from taxi_planner.errors import InfeasibleError, InputError
from taxi_planner.model import vehicle as model
from taxi_planner.model.flyability import reversal_rows
from taxi_planner.params import Params
from taxi_planner.plan import blended_steering, plan_on_grid, plan_route, resample
from taxi_planner.plan import route as plan_pipeline
from taxi_planner.plan import sequential as plan_sequential
from taxi_planner.route.geometry import SmoothPath, build_grid
from taxi_planner.route.load import RouteInput
from taxi_planner.route.prepare import prepare_route
from taxi_planner.route.schedule import StartState


def test_straight_line_bang_bang_closed_form():
    """Time-optimal on a straight with only the torque bound active: accelerate at
    (2 T_max / R_R - F_r) / m, brake at (2 T_max / R_R + F_r) / m."""
    p = PAPER.replace("motor", power_slope=0.0).replace(
        "planner", epsilon=1.0, ds_straight=2.0, ds_curve=2.0, power_model="line")
    length = 300.0
    plan = plan_route(RouteInput(np.array([0.0, length]), np.zeros(2), "line"), p)
    ac, mo, pl = p.aircraft, p.motor, p.planner
    a1 = (2 * mo.torque_max / ac.wheel_radius - ac.rolling_resistance) / ac.mass
    a2 = (2 * mo.torque_max / ac.wheel_radius + ac.rolling_resistance) / ac.mass
    v0, ve = pl.start_speed, pl.end_speed
    vp = np.sqrt((length + v0**2 / (2 * a1) + ve**2 / (2 * a2)) / (1 / (2 * a1) + 1 / (2 * a2)))
    assert vp < pl.speed_limit_straight
    t_exact = (vp - v0) / a1 + (vp - ve) / a2
    assert plan.summary["travel_time_s"] == pytest.approx(t_exact, rel=2e-3)
    # the switch point lies between nodes: the node peak is within one interval of it
    assert vp * (1 - 5e-3) < plan.v.max() <= vp * (1 + 1e-6)
    np.testing.assert_allclose(plan.torque_left, plan.torque_right, atol=1e-3 * mo.torque_max)


def test_exact_power_model_respects_eq_12(reference_route, plan_T):
    """The exact model keeps |T| omega <= P_max with the true wheel speeds; the paper's
    line is optimistic between its points (model notes 7), so it is faster but over-asks."""
    p_max = plan_T.params.motor.power_max
    assert plan_T.summary["max_motor_power_w"] <= p_max * (1 + 1e-4)
    assert plan_T.summary["max_motor_power_w"] > 0.95 * p_max  # and the limit is used
    assert 2 <= plan_T.summary["iterations"] <= 30
    assert plan_T.summary["objective_change"] <= 1e-4
    line = plan_route(reference_route, PAPER.replace("planner", epsilon=1.0,
                                                        power_model="line"))
    assert line.summary["max_motor_power_w"] > 1.2 * p_max
    assert line.summary["travel_time_s"] < plan_T.summary["travel_time_s"]


def test_pareto_consistency(reference_route, plan_T, plan_C, plan_HT, plan_HC):
    """T is fastest, C uses least fuel; a mixed weight lies between; heat limits cost time."""
    sT, sC = plan_T.summary, plan_C.summary
    assert sT["travel_time_s"] < sC["travel_time_s"]
    assert sC["fuel_kg"] < sT["fuel_kg"]
    mid = plan_route(reference_route, PAPER.replace("planner", epsilon=0.02)).summary
    assert sT["travel_time_s"] <= mid["travel_time_s"] + 1e-6 <= sC["travel_time_s"] + 2e-6
    assert sC["fuel_kg"] <= mid["fuel_kg"] + 1e-6 <= sT["fuel_kg"] + 2e-6
    assert plan_HT.summary["travel_time_s"] > sT["travel_time_s"]
    assert plan_HT.summary["travel_time_s"] <= plan_HC.summary["travel_time_s"]
    assert plan_HC.summary["fuel_kg"] <= plan_HT.summary["fuel_kg"]


def test_heat_limit_holds_and_binds(plan_T, plan_HT):
    heat = max(plan_HT.summary["heat_left"], plan_HT.summary["heat_right"])
    assert heat <= HEAT_LIMIT_HT * (1 + 1e-6)
    assert heat == pytest.approx(HEAT_LIMIT_HT, rel=1e-3)
    assert max(plan_T.summary["heat_left"], plan_T.summary["heat_right"]) > HEAT_LIMIT_HT * 1.2
    assert max(plan_HT.temperature_left.max(), plan_HT.temperature_right.max()) < max(
        plan_T.temperature_left.max(), plan_T.temperature_right.max())


@pytest.mark.parametrize("which", ["plan_T", "plan_C", "plan_HC"])
def test_recomputed_from_arrays(which, request):
    plan = request.getfixturevalue(which)
    p, g = plan.params, plan.grid
    ac, apu = p.aircraft, p.apu
    # time: integrate ds / v exactly under constant acceleration per interval
    acc = np.diff(plan.v**2) / (2 * g.ds)
    # dv / acc cancels badly at near-constant speed; there ds / mean(v) is the same, exactly
    steady = np.abs(acc) < 1e-6
    dt = np.where(steady, g.ds / (0.5 * (plan.v[:-1] + plan.v[1:])),
                  np.diff(plan.v) / np.where(steady, 1.0, acc))
    assert np.sum(dt) == pytest.approx(plan.summary["travel_time_s"], rel=1e-6)
    np.testing.assert_allclose(plan.t[-1], plan.summary["travel_time_s"])
    # fuel in the time domain (eq. 14 integrated over t, with the held torques and the exact
    # v(t) of each interval: the mean of v over dt is ds / dt) vs eq. (32) over s
    tl, tr = plan.held("torque_left"), plan.held("torque_right")
    flow = model.fuel_flow(tl, tr, g.ds / dt, ac, apu)
    assert np.sum(dt * flow) == pytest.approx(plan.summary["fuel_kg"], rel=1e-9)
    # equations of motion from the returned arrays, at the interval midpoints
    kappa, kappa_rate = model.interval_curvature(g.s, g.curvature)
    np.testing.assert_allclose(plan.held("a"), acc, rtol=1e-9, atol=1e-12)
    res = model.dynamics_residuals(acc, 0.5 * (plan.v[:-1] ** 2 + plan.v[1:] ** 2), tl, tr,
                                   plan.held("nose_gear_force"), kappa, kappa_rate,
                                   plan.slip, ac)
    assert np.abs(res[:2]).max() < 1e-3 * ac.nose_force_max
    # bounds
    mo = p.motor
    assert np.abs(plan.torque_left).max() <= mo.torque_max * (1 + 1e-6)
    assert np.abs(plan.nose_gear_force).max() <= ac.nose_force_max * (1 + 1e-6)
    assert np.all(plan.v <= g.speed_limit * (1 + 1e-6))
    assert plan.v[0] == pytest.approx(p.planner.start_speed, rel=1e-4)
    assert plan.v[-1] == pytest.approx(p.planner.end_speed, rel=1e-4)


def test_steering_inverts_the_tyre_model(plan_C):
    ac = plan_C.params.aircraft
    kappa = model.interval_curvature(plan_C.grid.s, plan_C.grid.curvature)[0]
    phi = model.nose_kinematic_angle(kappa, plan_C.slip, ac)
    delta = plan_C.held("steering_angle")
    f_cf = ac.nose_cornering_stiffness * (delta - phi)  # eq. (4), linear tyre
    np.testing.assert_allclose(f_cf * np.cos(delta), plan_C.held("nose_gear_force"), atol=1e-6)
    assert np.abs(plan_C.steering_angle).max() < 0.2  # paper Fig. 5: about 0.1 rad


def test_tight_turn_is_infeasible_with_diagnosis():
    """The paper's model cannot fly R = 50 m at 10 kt (model notes 3)."""
    th = np.linspace(0, np.pi / 2, 80)
    x = np.concatenate([np.linspace(-200, -2, 50), 50 * np.sin(th),
                        np.full(50, 50.0)])
    y = np.concatenate([np.zeros(50), 50 * (1 - np.cos(th)), np.linspace(52, 250, 50)])
    p = PAPER.replace("planner", lateral_acceleration_max=0.52)
    with pytest.raises(InfeasibleError) as info:
        plan_route(RouteInput(x, y, "tight"), p)
    msg = str(info.value)
    # the curvature jumps at the arc ends; the spline rounds them to R of about 46-50 m
    assert re.search(r"turn at s = \d+ m \(R = (4[5-9]|50) m\)", msg), msg
    assert "nose-gear force" in msg or "torque" in msg
    # the paper's model is not elastic: the diagnosis is of its limits at the turn's speed
    # limit, not of an elastic solve's slack (which would blame the sideslip model)
    assert re.search(r"at the [\d.]+ m/s limit$", msg) and "sideslip" not in msg, msg


def test_heat_limit_too_small_is_diagnosed(reference_route):
    p = PAPER.replace("planner", epsilon=1.0, heat_limit=1e8)
    with pytest.raises(InfeasibleError, match="heat_limit"):
        plan_route(reference_route, p)


def test_resample_fixed_step(plan_C):
    """Each sample lies exactly on the plan: b = v^2 is linear in s within an interval
    (constant acceleration), so the time to reach s from node k is 2 (s - s_k) / (v_k + v(s))."""
    out = resample(plan_C, 0.5)
    g = plan_C.grid
    assert out["t"][0] == 0.0 and 0.0 < np.diff(out["t"])[-1] <= 0.5 + 1e-12
    assert np.all(np.diff(out["t"]) > 0)
    np.testing.assert_allclose(np.diff(out["t"])[:-1], 0.5)
    assert out["t"][-1] == pytest.approx(plan_C.t[-1])
    assert out["s"][-1] == pytest.approx(g.s[-1], abs=1e-6)
    assert np.all(np.diff(out["s"]) >= -1e-9)
    k = np.clip(np.searchsorted(g.s, out["s"], side="right") - 1, 0, g.s.size - 2)
    b = plan_C.v[k] ** 2 + (plan_C.v[k + 1] ** 2 - plan_C.v[k] ** 2) * (out["s"] - g.s[k]) / g.ds[k]
    v = np.sqrt(b)
    np.testing.assert_allclose(out["v"], v, rtol=1e-7, atol=1e-9)
    t = plan_C.t[k] + 2 * (out["s"] - g.s[k]) / (plan_C.v[k] + v)
    np.testing.assert_allclose(out["t"], t, atol=1e-6)
    np.testing.assert_allclose(out["a"], (plan_C.v[k + 1] ** 2 - plan_C.v[k] ** 2)
                               / (2 * g.ds[k]), atol=1e-9)
    # the efforts are held over their interval (the sample at a node starts the next one)
    kt = np.clip(np.searchsorted(plan_C.t, out["t"], side="right") - 1, 0, g.s.size - 2)
    np.testing.assert_array_equal(out["torque_left"], plan_C.torque_left[kt])
    # the steering angle: the lines between the intervals' midpoints, corners rounded
    # (blended_steering); the rate within the planned steps, the angle near the lines
    t_mid = 0.5 * (plan_C.t[:-1] + plan_C.t[1:])
    delta = plan_C.held("steering_angle")
    steps = np.abs(np.diff(delta) / np.diff(t_mid)).max()
    assert steps > 0 and np.abs(out["steering_rate"]).max() <= steps * (1 + 1e-12)
    lin = np.interp(out["t"], t_mid, delta)
    assert np.abs(out["steering_angle"] - lin).max() <= steps * np.diff(t_mid).max() / 4
    # exactly: blended_steering through (0, delta_0), the midpoints and (t_end, delta_last)
    knots = np.concatenate([[0.0], t_mid, [plan_C.t[-1]]])
    angle, rate = blended_steering(knots, np.concatenate([delta[:1], delta, delta[-1:]]),
                                   out["t"])
    np.testing.assert_array_equal(out["steering_angle"], angle)
    np.testing.assert_array_equal(out["steering_rate"], rate)
    # the path and the sideslip at each sample's s, linear between the nodes
    for key, nodes in (("x", g.x), ("y", g.y), ("heading", g.heading),
                       ("sideslip", plan_C.sideslip)):
        np.testing.assert_allclose(out[key], nodes[k] + (nodes[k + 1] - nodes[k])
                                   * (out["s"] - g.s[k]) / g.ds[k], rtol=0, atol=1e-9)
    assert np.ptp(out["x"]) > 100 and np.ptp(out["y"]) > 100 and np.ptp(out["heading"]) > 1


def test_resample_period_and_the_last_step(plan_C):
    """The period must be positive; a last sample within 1e-9 s of the end is the end (no
    second sample a fraction of a nanosecond later)."""
    for bad in (0.0, -0.5):
        with pytest.raises(ValueError, match="period must be positive"):
            resample(plan_C, bad)
    end = plan_C.t[-1]
    period = (end - 5e-10) / 400
    out = resample(plan_C, period)
    assert out["t"].size == 401 and out["t"][-1] == pytest.approx(end, abs=1e-9)
    assert np.diff(out["t"]).min() > 0.99 * period


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(st.floats(0.05, 3.0), min_size=2, max_size=12),
       st.lists(st.floats(-1.0, 1.0), min_size=13, max_size=13))
@example([1.0, 1.0, 3.0, 2.5, 2.5, 2.25, 2.75, 2.91015625, 2.345703125, 0.05, 1.25],
         [0.0] * 10 + [1.0, 0.0, 0.0])  # a 0.05 s corner: central differences miss by 1 %
def test_blended_steering_is_c1_and_keeps_the_rate(spans, angles):
    knots = np.concatenate([[0.0], np.cumsum(spans)])
    angle = np.array(angles[:knots.size])
    t = np.linspace(0.0, knots[-1], 20001)
    value, rate = blended_steering(knots, angle, t)
    slope = np.diff(angle) / np.diff(knots)
    top = np.abs(slope).max()
    assert np.abs(rate).max() <= top * (1 + 1e-12)  # never beyond the steeper segment
    assert np.abs(np.diff(rate)).max() <= 0.05 * top + 1e-12  # no jump in the rate
    # the rate is the angle's derivative. For a C1 curve whose curvature is piecewise constant,
    # central differences are within half the rate's largest sample step of the derivative, and
    # the trapezoidal integral of the rate is exact but for dt * step / 8 at each kink of the
    # rate (two per corner): bounds from the sampling alone, not from the example
    dt, step = t[1] - t[0], np.abs(np.diff(rate)).max()
    np.testing.assert_allclose(np.gradient(value, t)[1:-1], rate[1:-1], atol=0.5 * step + 1e-9)
    integral = angle[0] + np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * dt)])
    np.testing.assert_allclose(integral, value, atol=2 * knots.size * dt * step / 8 + 1e-9)
    # and the angle ends and starts on the lines
    assert value[0] == pytest.approx(angle[0]) and value[-1] == pytest.approx(angle[-1])


def test_plan_json_of_the_paper_model_has_no_sideslip(plan_C):
    """The paper's cornering model has no sideslip: the plan JSON's solution leaves it out
    (test_online_core checks a plan with one)."""
    out = plan_C.to_dict()
    assert out["cornering_model"] == "paper" and "sideslip" not in out["solution"]
    assert out["solution"]["v"] == plan_C.v.tolist()
    assert out["objective"] == {"epsilon": 0.0, "heat_limit": None}


def test_grid_plan_reuses_grid(plan_C):
    again = plan_on_grid(plan_C.grid, plan_C.params)
    assert again.summary["fuel_kg"] == pytest.approx(plan_C.summary["fuel_kg"], rel=1e-6)


def test_route_from_smooth_samples():
    path = SmoothPath(np.linspace(0, 1000, 11), np.zeros(11))
    grid = build_grid(path, Params().planner)
    assert grid.n_points == 51


def test_corner_torques_do_not_chatter(plan_C):
    """Inside constant-radius arcs the speed is nearly constant; the torque must not jump
    between neighbouring intervals (as it did with the odd-even mode of trapezoidal
    collocation at the nodes)."""
    g = plan_C.grid
    kappa, kappa_rate = model.interval_curvature(g.s, g.curvature)
    arc = (np.abs(kappa_rate) < 1e-9) & (np.abs(kappa) > 1.0 / 1000.0)
    t_avg = 0.5 * (plan_C.held("torque_left") + plan_C.held("torque_right"))
    jumps = np.abs(np.diff(t_avg))[arc[:-1] & arc[1:]]
    assert jumps.size > 100
    assert np.quantile(jumps, 0.95) < 0.01 * plan_C.params.motor.torque_max


# two 150 m legs with a turn of 20 deg between them, which smoothing rounds by a fillet
BEND = RouteInput(np.array([0.0, 150.0, 150.0 + 150.0 * np.cos(np.radians(20.0))]),
                  np.array([0.0, 0.0, 150.0 * np.sin(np.radians(20.0))]), "bend")


def test_plan_route_times_the_preparation_and_reports_the_fillets(monkeypatch):
    """plan_route's summary: the route preparation's time (smoothing and the grid) and the
    wall time, both from plan_route's own start; the smoothing's deviation and smallest
    fillet radius from the prepared route; the start state kept on the plan. On a clock that
    only the preparation advances (by 7 s), both times are 7 s."""
    clock = [1000.0]
    monkeypatch.setattr(plan_pipeline, "time", SimpleNamespace(perf_counter=lambda: clock[0]))
    prepared = []

    def prepare(*args):
        prepared.append(prepare_route(*args))
        clock[0] += 7.0
        return prepared[-1]

    monkeypatch.setattr(plan_pipeline, "prepare_route", prepare)
    start = StartState(s=20.0, speed=2.0, acceleration=0.1)
    plan = plan_route(BEND, PAPER.replace("planner", epsilon=1.0), start=start)
    s = plan.summary
    assert s["prepare_time_s"] == 7.0 and s["wall_time_s"] == 7.0
    assert plan.start is start
    assert s["start"] == {"s_m": 20.0, "speed_mps": 2.0, "acceleration_mps2": 0.1}
    smoothed = prepared[0].smoothed
    assert s["smoothing_max_deviation_m"] == smoothed.max_deviation > 0.0
    radius = min(c.radius for c in smoothed.corners)
    assert s["min_fillet_radius_m"] == radius >= PAPER.planner.min_turn_radius
    assert plan.grid.curvature.max() == pytest.approx(1 / radius, rel=1e-6)


def test_arrive_by_must_be_a_positive_time(monkeypatch):
    """arrive_by (s after the start) is refused at 0, below it and when not finite; any
    positive time, under a second too, goes on to the route's preparation."""
    class Prepared(Exception):
        pass

    def prepare(route, planner, start, arrive_by):
        raise Prepared(arrive_by)

    monkeypatch.setattr(plan_pipeline, "prepare_route", prepare)
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(InputError, match=r"arrive_by = .* must be positive"):
            plan_route(BEND, Params(), arrive_by=bad)
    for good in (1e-3, 0.5, 1.0, 600.0):
        with pytest.raises(Prepared) as reached:
            plan_route(BEND, Params(), arrive_by=good)
        assert reached.value.args == (good,)


def test_temperature_rows_enter_within_the_thermal_margin():
    """The sequential loop adds the temperature rows (13) once the hottest motor is within
    THERMAL_MARGIN of the rise over ambient below motor.temperature_max, and only where the
    temperature limit is on."""
    p = Params()
    mo = p.motor
    rise = mo.temperature_max - mo.ambient_temperature
    edge = mo.temperature_max - plan_sequential.THERMAL_MARGIN * rise
    assert edge == pytest.approx(136.5)  # 150 degC, 15 degC ambient
    near = plan_sequential._near_thermal_limit
    for hot in (edge + 0.01 * rise, mo.temperature_max, mo.temperature_max + 10.0):
        assert near(hot, p)
        assert not near(hot, p.replace("planner", thermal_limit="none"))
    for cool in (edge - 0.01 * rise, mo.ambient_temperature):
        assert not near(cool, p)


def test_reversal_rows_accumulate_and_report_a_reversal():
    """_add_reversal_rows: the rows of this iterate's reversals of the nose-gear force and of
    the differential torque T_r - T_l join those kept from earlier iterates, and it reports
    whether the iterate had a reversal (then the loop goes on)."""
    p = Params()
    f_max, t_max = p.aircraft.nose_force_max, p.motor.torque_max
    zigzag = np.array([0.0, 0.5, -0.5, 0.0, 0.0])  # two reversals, steps > 10 % of the bound
    calm = np.array([0.0, 0.1, 0.2, 0.3, 0.3])

    def sol(force, diff):
        return SimpleNamespace(nose_force=force, torque_l=-0.5 * diff, torque_r=0.5 * diff)

    add = plan_sequential._add_reversal_rows
    rows = (set(), set())
    assert add(rows, sol(calm * f_max, calm * t_max), p) is False and rows == (set(), set())
    force_rows = reversal_rows(zigzag * f_max, f_max)
    assert len(force_rows) == 2
    assert add(rows, sol(zigzag * f_max, calm * t_max), p) is True
    assert rows == (force_rows, set())
    torque_rows = reversal_rows(zigzag * t_max, t_max)
    assert add(rows, sol(calm * f_max, zigzag * t_max), p) is True
    assert rows == (force_rows, torque_rows)  # kept, and added to
    assert add(rows, sol(calm * f_max, calm * t_max), p) is False
    assert rows == (force_rows, torque_rows)


def test_limit_slack_is_the_largest_of_any_limit():
    """The limit slack that keeps the loop going and makes a plan infeasible: the largest of
    any flyability limit's or deadline's, 0 without any."""
    slack = plan_sequential.limit_slack
    assert slack(SimpleNamespace(limit_slack=None)) == 0.0
    assert slack(SimpleNamespace(limit_slack={})) == 0.0
    assert slack(SimpleNamespace(limit_slack={
        "jerk": np.array([0.0, 2e-6]), "temperature": np.array([0.0, 0.0, 0.25]),
        "deadline": np.zeros(1)})) == 0.25


@pytest.mark.parametrize("status", ["infeasible", "infeasible_inaccurate"])
def test_an_infeasible_answer_is_diagnosed_by_its_deadline_if_it_has_one(monkeypatch, status):
    """_accept's dispatch: an infeasible answer (either status) on a grid with a deadline gets
    the deadline's diagnosis (the earliest arrival), one without a deadline the limits' one."""
    monkeypatch.setattr(plan_pipeline, "_deadline_diagnosis", lambda *_: "the deadline's")
    monkeypatch.setattr(plan_pipeline, "diagnose_infeasible", lambda *_: "the limits'")
    grid = build_grid(SmoothPath([0.0, 100.0, 200.0], [0.0, 0.0, 0.0]), Params().planner)
    deadline = np.full(grid.n_points, np.nan)
    deadline[-1] = 60.0
    sol = SimpleNamespace(status=status, slack=None, limit_slack={"deadline": np.zeros(1)})
    for g, why in ((dataclasses.replace(grid, deadline=deadline), "the deadline's"),
                   (grid, "the limits'")):
        with pytest.raises(InfeasibleError, match=f"^{why}$"):
            plan_pipeline._accept(g, Params(), None, sol, None, None)


def test_plan_on_grid_reports_the_solvers_own_times_and_no_warm_start(monkeypatch):
    """A cold plan's solve and build times are its solve's own (nothing added), and it has no
    warm start and no fallback reason; a plan of the paper's one-solve model given a seed
    (power line) says there is nothing to warm-start."""
    solved, real = [], plan_pipeline.solve_sequential

    def spy(*args):
        solved.append(real(*args))
        return solved[-1]

    monkeypatch.setattr(plan_pipeline, "solve_sequential", spy)
    plan = plan_route(BEND, PAPER)
    sol = solved[0].solution
    assert len(solved) == 1
    assert plan.summary["solve_time_s"] == sol.solve_time
    assert plan.summary["build_time_s"] == sol.setup_time
    assert plan.summary["warm_start"] is False and "warm_start_fallback" not in plan.summary
    line = PAPER.replace("planner", power_model="line")  # no sequential loop
    seeded = plan_on_grid(plan.grid, line, warm=plan)
    assert seeded.summary["warm_start"] is False
    assert seeded.summary["warm_start_fallback"] == "one convex solve: nothing to warm-start"


def test_a_failed_sideslip_step_is_retried_with_a_halved_trust_region(monkeypatch):
    """A sideslip solve that fails numerically (solver_error) is retried from the same point
    with half the trust region; each solved step lets it regrow (doubled, at most
    BETA_TRUST). Here the first two solves fail: trust regions 1, 1/2, 1/4, then 1/2, 1
    (of BETA_TRUST); the failures count as solves."""
    solves = watch_solves(monkeypatch, lambda k, new: dataclasses.replace(
        new, status="solver_error") if k <= 2 else new)
    plan = plan_route(BEND, Params())
    trusts = [request.beta_trust for request, _ in solves]
    full = plan_sequential.BETA_TRUST
    assert trusts[:5] == [full, full / 2, full / 4, full / 2, full]
    assert set(trusts[4:]) == {full}
    assert plan.summary["iterations"] == len(trusts)
    assert plan.summary["solver_status"] in plan_sequential.SOLVED


def test_the_loop_reports_its_last_sideslip_change(monkeypatch):
    """summary["sideslip_change_rad"]: the largest change of beta from the last solve's
    linearisation point to its answer (0.0 for the models without sideslip)."""
    solves = watch_solves(monkeypatch)
    plan = plan_route(BEND, Params())
    request, last = solves[-1]
    point, beta = request.beta_hat, last.beta
    assert plan.summary["sideslip_change_rad"] == float(np.max(np.abs(beta - point))) > 0.0
    line = plan_route(BEND, PAPER.replace("planner", power_model="line"))
    assert line.summary["sideslip_change_rad"] == 0.0


def test_a_warm_loop_that_does_not_settle_falls_back_to_a_cold_start(monkeypatch):
    """With a budget of one solve, a warm start (from a plan with the full torque, for the
    motors derated to 0.8) cannot settle: the plan is the cold loop's, and says why."""
    plan = plan_route(BEND, PAPER)
    monkeypatch.setattr(plan_sequential, "SEQ_MAX_ITER", 1)
    derated = PAPER.replace("motor", torque_max=0.8 * PAPER.motor.torque_max)
    again = plan_on_grid(plan.grid, derated, warm=plan)
    assert again.summary["warm_start"] is False
    assert again.summary["warm_start_fallback"] == ("the warm-started loop did not settle in "
                                                    "1 solves")


def test_an_iterate_that_needs_limit_slack_does_not_settle_the_loop(monkeypatch):
    """The loop's zero-slack test: the iterate that would settle it, given a limit slack of
    0.5 (as if a linearised row had needed it), is not accepted; the loop goes on, and the
    next solve (without it) settles."""
    cold = plan_route(BEND, Params())
    n = cold.summary["iterations"]
    watch_solves(monkeypatch, lambda k, new: dataclasses.replace(new, limit_slack={
        **new.limit_slack, "steering_angle": np.array([0.5])}) if k == n else new)
    plan = plan_route(BEND, Params())
    assert plan.summary["iterations"] == n + 1
    assert plan.summary["fuel_kg"] == pytest.approx(cold.summary["fuel_kg"], rel=1e-4)


@pytest.mark.parametrize("eigenvalue, expected", [
    (0.0, 1.0),  # the map converges by itself: no damping
    (-1.0, 0.5),  # a two-cycle: relaxation 1/2 lands on the fixed point
    (-0.5, 1 / 1.5),  # in between: 1 / (1 - lambda)
    (0.8, 1.0),  # a slow monotone map: at most 1, never over-relaxed
    (-3.0, plan_sequential.RELAXATION),  # at least RELAXATION
])
def test_aitken_relaxation_on_a_linear_map(eigenvalue, expected):
    """plan._aitken on x -> x* + lambda (x - x*): after two relaxed steps its factor is
    Aitken's 1 / (1 - lambda), clipped to [RELAXATION, 1]; with no previous step,
    RELAXATION."""
    fixed = np.array([1.0, -2.0, 0.5])

    def step(x):  # the solution's step from the linearisation point x
        return fixed + eigenvalue * (x - fixed) - x

    assert plan_sequential._aitken(1.0, step(np.zeros(3)), None) == plan_sequential.RELAXATION
    x, w, last = np.zeros(3), 1.0, None
    for _ in range(2):
        r = step(x)
        w = 1.0 if last is None else plan_sequential._aitken(w, r, last)
        x, last = x + w * r, r
    assert w == pytest.approx(expected, rel=1e-9)


def test_aitken_carries_the_previous_factor():
    """w_k = -w_k-1 r_k-1 . (r_k - r_k-1) / |r_k - r_k-1|^2, by hand: w_k-1 = 0.6,
    r_k-1 = (1, 0), r_k = (0.2, 0.1) give 0.6 * 0.8 / 0.65; no change of step, RELAXATION."""
    last, step = np.array([1.0, 0.0]), np.array([0.2, 0.1])
    assert plan_sequential._aitken(0.6, step, last) == pytest.approx(0.6 * 0.8 / 0.65, rel=1e-12)
    assert plan_sequential._aitken(0.6, last, last) == plan_sequential.RELAXATION


def test_the_relaxation_is_judged_on_the_sideslip_steps():
    """plan._lin_step: with the sideslip model the steps of beta alone (scaled by
    BETA_TRUST), since the speeds' steps carry the bang-bang near-ties; without it, b's (by
    the largest speed limit squared) and a's."""
    sol = SimpleNamespace(b=np.array([4.0, 9.0]), a=np.array([0.5]), beta=np.array([0.01, 0.03]))
    grid = SimpleNamespace(speed_limit=np.array([2.0, 4.0]))
    b_lin, a_hat, beta_lin = np.array([1.0, 1.0]), np.array([0.0]), np.array([0.0, 0.01])
    np.testing.assert_allclose(plan_sequential._lin_step(sol, b_lin, a_hat, beta_lin, grid),
                               np.array([0.01, 0.02]) / plan_sequential.BETA_TRUST)
    np.testing.assert_allclose(plan_sequential._lin_step(sol, b_lin, a_hat, None, grid),
                               [3.0 / 16, 8.0 / 16, 0.5])
