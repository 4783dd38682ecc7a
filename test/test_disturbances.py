"""The mock aircraft's disturbances (issue 10): resistive force, derating, holds, plan switches.

Plain numpy, no ROS: closed forms on a straight, and closed-loop runs of real plans."""

import math

import numpy as np
import pytest

from taxi_planner.errors import InputError
from taxi_planner.params import Params
from taxi_planner.plan import plan_route, resample
from taxi_planner.route.geometry import SmoothPath
from taxi_planner.route.load import RouteInput
from taxi_planner.route.schedule import StartState
from taxi_planner.sim.disturbances import (
    BRAKE_DECELERATION_MAX,
    HOLD_DECELERATION,
    Disturbances,
)
from taxi_planner.sim.tracking import MockAircraft, Reference, path_from_poses, run_closed_loop
from taxi_planner.sim.vehicle import Command, State, rk4_step

P = Params()
AC, MO = P.aircraft, P.motor
STRAIGHT = RouteInput(np.linspace(0.0, 1500.0, 4), np.zeros(4), "straight")
KM = RouteInput(np.array([0.0, 400.0, 400.0, 700.0]), np.array([0.0, 0.0, 300.0, 300.0]), "km")


def test_resistive_force_in_the_equations_of_motion():
    """Constant torque on a straight below the power knee: v = v0 + a t exactly, with
    a = (2 T / R - mu_R m g - F) / m; without torque the force adds to the rolling drag."""
    force, torque = 3000.0, 5000.0
    state = State(vx=3.0)
    for _ in range(200):
        state = rk4_step(state, Command(torque, torque, 0.0), 0.01, P, resistive_force=force)
    a = (2 * torque / AC.wheel_radius - AC.rolling_resistance - force) / AC.mass
    assert state.vx == pytest.approx(3.0 + 2.0 * a, rel=1e-9)
    assert state.x == pytest.approx(3.0 * 2.0 + 0.5 * a * 4.0, rel=1e-9)
    coast = State(vx=8.0)
    for _ in range(100):
        coast = rk4_step(coast, Command(0.0, 0.0, 0.0), 0.01, P, resistive_force=force)
    assert (8.0 - coast.vx) == pytest.approx((AC.rolling_resistance + force) / AC.mass,
                                             rel=1e-6)


def test_parked_aircraft_stays_put_and_cools():
    state = State(x=5.0, vx=0.04, theta_l=80.0, theta_r=60.0)
    for _ in range(100):
        state = rk4_step(state, Command(9000.0, 9000.0, 0.3, parked=True), 0.01, P,
                         resistive_force=5000.0)
    assert (state.x, state.vx, state.vy, state.r) == (5.0, 0.0, 0.0, 0.0)
    assert state.fuel == pytest.approx(P.apu.idle_fuel_flow * 1.0, rel=1e-9)
    assert state.theta_l < 80.0 and state.theta_r < 60.0


def _straight_mock(disturbances, v0=0.5, torque=50000.0):
    """A reference asking for far more torque than the motors give, at low speed."""
    ref = Reference(t=np.array([0.0, 60.0]), s=np.array([0.0, 1000.0]),
                    v=np.array([v0, 30.0]), torque_l=np.full(2, torque),
                    torque_r=np.full(2, torque), steering=np.zeros(2))
    return MockAircraft(P, SmoothPath(np.array([0.0, 2000.0]), np.zeros(2)), ref,
                        disturbances=disturbances)


def _acceleration(mock, t0, t1):
    mock.advance(t0 - mock.time)
    v0 = mock.state.vx
    mock.advance(t1 - t0)
    return (mock.state.vx - v0) / (t1 - t0)


def test_torque_clipped_after_the_derate_time():
    """Saturated motors below the power knee: the acceleration is (2 T_cap / R - F_r) / m
    with T_cap = torque_max before derate_time and k torque_max after it."""
    k = 0.5
    mock = _straight_mock(Disturbances(derate_time=4.0, derate_factor=k))
    assert mock.torque_limit == MO.torque_max
    before = _acceleration(mock, 1.0, 3.0)
    after = _acceleration(mock, 5.0, 7.0)
    assert mock.torque_limit == pytest.approx(k * MO.torque_max)
    assert mock.state.vx * MO.torque_max / AC.wheel_radius < MO.power_max  # below the knee
    cap = (2 * MO.torque_max / AC.wheel_radius - AC.rolling_resistance) / AC.mass
    derated = (2 * k * MO.torque_max / AC.wheel_radius - AC.rolling_resistance) / AC.mass
    assert before == pytest.approx(cap, rel=1e-6)
    assert after == pytest.approx(derated, rel=1e-6)
    assert mock.summary()["torque_limit_nm"] == pytest.approx(k * MO.torque_max)


@pytest.mark.parametrize("kwargs, text", [
    ({"hold_s": -1.0}, "hold_s = -1.0 must be a finite number >= 0 m"),
    ({"hold_s": 100.0, "hold_duration": -5.0}, "hold_duration = -5.0 must be"),
    ({"hold_duration": math.nan}, "hold_duration = nan"),
    ({"derate_time": -1.0}, "derate_time = -1.0 must be"),
    ({"derate_factor": 0.0}, "derate_factor = 0 must be in (0, 1]"),
    ({"derate_factor": 1.5}, "derate_factor = 1.5 must be in (0, 1]"),
    ({"resistive_force": math.inf}, "resistive_force = inf must be a finite number N"),
])
def test_bad_disturbances_name_the_parameter(kwargs, text):
    with pytest.raises(InputError) as err:
        Disturbances(**kwargs)
    assert str(err.value).startswith(text) and "\n" not in str(err.value)


def test_wheel_brake_force_in_the_equations_of_motion():
    state = State(vx=10.0)
    brake = 2.0 * AC.mass
    for _ in range(100):
        state = rk4_step(state, Command(0.0, 0.0, 0.0, brake=brake), 0.01, P)
    assert (10.0 - state.vx) == pytest.approx(2.0 + AC.rolling_resistance / AC.mass, rel=1e-6)


@pytest.fixture(scope="module")
def straight_plan():
    return plan_route(STRAIGHT, P.replace("planner", end_speed=0.0))


def _path(plan):
    """The plan's path as the mock node gets it (the speed_profile's poses)."""
    g = plan.grid
    return path_from_poses(g.x, g.y, g.heading)


def _reference(plan):
    return Reference.from_resampled(resample(plan, 0.5))


def _mock(plan, disturbances=None):
    return MockAircraft(plan.params, _path(plan), _reference(plan), disturbances=disturbances)


@pytest.fixture(scope="module")
def undisturbed(straight_plan):
    return run_closed_loop(_mock(straight_plan))


def test_hold_on_a_straight(straight_plan, undisturbed):
    """Stops within 1 m of S, stands for the duration (one step), then arrives about the
    duration (plus braking and re-accelerating) later than without the hold, never faster
    than the plan."""
    stop, dwell = 700.0, 30.0
    mock = _mock(straight_plan, Disturbances(hold_s=stop, hold_duration=dwell))
    positions, after = [], []
    while not mock.arrived and mock.time < 400.0:
        mock.step()
        if mock.hold.held:
            positions.append((mock.state.x, mock.route_s))
        elif mock.hold.released is not None:
            after.append(mock.state.vx)
    out = mock.summary()
    assert abs(out["hold_stopped_at_m"] - stop) < 1.0
    assert abs(out["hold_released_s"] - out["hold_started_s"] - dwell) <= mock.dt + 1e-9
    assert len(positions) == pytest.approx(dwell / mock.dt, abs=1)
    assert np.ptp([p[0] for p in positions]) == 0.0  # on the brakes it does not move
    assert max(after) <= straight_plan.v.max() + 0.05  # it does not race to catch up
    # late by the hold, the braking (at least v / 2a: 7.7 s from 15.4 m/s at 1 m/s^2) and
    # the re-acceleration, slow near the top speed where the motors' power bound leaves
    # about 0.1 m/s^2 (measured: 27.3 s beyond the hold)
    late = out["travel_time_s"] - undisturbed["travel_time_s"]
    v_top = float(straight_plan.v.max())
    assert dwell + v_top / (2 * HOLD_DECELERATION) <= late <= dwell + 35.0
    assert out["final_position_error_m"] < 5.0
    assert out["fuel_kg"] > undisturbed["fuel_kg"]  # the APU idles through the hold


def test_hold_it_cannot_stop_for_in_time(straight_plan):
    """Ordered 20 m ahead at speed: it brakes at once, at the brakes' most, and stops past S."""
    mock = _mock(straight_plan)
    while mock.route_s < 500.0:
        mock.step()
    speed, s0 = mock.state.vx, mock.route_s
    mock.set_disturbances(Disturbances(hold_s=520.0, hold_duration=5.0))
    while not mock.hold.held:
        assert mock.time < 200.0
        mock.step()
    hardest = speed**2 / (2 * (BRAKE_DECELERATION_MAX + AC.rolling_resistance / AC.mass))
    assert s0 + hardest - 0.5 < mock.hold.stopped_at < s0 + hardest + 5.0
    assert mock.hold.stopped_at > 520.0
    run_closed_loop(mock)
    assert mock.arrived


def test_resistive_force_closed_loop_still_arrives(straight_plan, undisturbed):
    out = run_closed_loop(_mock(straight_plan, Disturbances(resistive_force=2000.0)))
    assert out["travel_time_s"] == pytest.approx(undisturbed["travel_time_s"], rel=0.05)
    assert out["fuel_drive_kg"] > undisturbed["fuel_drive_kg"]  # the motors push harder


@pytest.fixture(scope="module")
def km_plan():
    return plan_route(KM, P.replace("planner", end_speed=0.0))


def test_follow_the_same_plan_changes_nothing(km_plan):
    """Switching mid-run to the same plan at the same reference time: same arrival."""
    alone = run_closed_loop(_mock(km_plan))
    mock = _mock(km_plan)
    mock.advance(40.0)
    before = mock.state
    mock.follow(_path(km_plan), _reference(km_plan), mock.ref_time)
    assert mock.state == before and mock.plans == 2
    out = run_closed_loop(mock)
    assert out["travel_time_s"] == pytest.approx(alone["travel_time_s"], abs=0.2)
    assert out["final_position_error_m"] < 5.0


def test_follow_a_replan_from_the_state(km_plan):
    """A replan of the rest of the route from the aircraft's state (s from s0, as the core
    numbers it): route s carries on, the aircraft drives the new plan to the end."""
    mock = _mock(km_plan)
    mock.advance(30.0)
    s0, v0 = mock.route_s, math.hypot(mock.state.vx, mock.state.vy)
    replan = plan_route(KM, km_plan.params, start=StartState(s=s0, speed=v0))
    mock.follow(_path(replan), _reference(replan), 0.0)
    assert mock.route_s == pytest.approx(s0, abs=1.0)
    assert mock.s < 1.0  # the new path starts at the aircraft
    out = run_closed_loop(mock)
    assert out["travel_time_s"] == pytest.approx(30.0 + replan.summary["travel_time_s"],
                                                 rel=0.02)
    assert out["final_position_error_m"] < 5.0 and out["max_cross_track_error_m"] < 1.5
    assert mock.route_s == pytest.approx(km_plan.grid.s[-1], abs=5.0)
