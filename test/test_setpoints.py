"""Setpoints a JointTrajectory consumer accepts: times, derivatives, end at rest (no DDS)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route, resample, setpoint_arrays  # noqa: E402
from taxi_planner.plan.verify import LIMIT_TOL  # noqa: E402
from taxi_planner.ros.convert import (  # noqa: E402
    duration,
    plan_to_setpoints,
    setpoints_to_reference,
    to_nanoseconds,
)
from taxi_planner.route.load import RouteInput  # noqa: E402

KM = RouteInput(np.array([0.0, 400.0, 400.0, 700.0]), np.array([0.0, 0.0, 300.0, 300.0]), "km")
FINE = 0.01  # s
# trapezoid rule at FINE sampling: |dp/dt - (v_k + v_k+1)/2| per joint (path m/s, wheels
# rad/s, nose gear rad/s); velocity is the time derivative of position to these
TRAPEZOID_TOL = np.array([1e-3, 2e-3, 2e-3, 5e-3])


@pytest.fixture(scope="module")
def plan():
    return plan_route(KM, Params().replace("planner", end_speed=0.0))


@settings(derandomize=True)
@given(st.floats(0.0, 1e6))
@example(62.9999999996)  # rounds up to a whole second: the carry goes into sec
def test_duration_rounds_with_carry(t):
    d = duration(t)
    assert 0 <= d.nanosec < 1_000_000_000
    assert to_nanoseconds(d) == round(t * 1e9)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(st.floats(0.01, 10.0))
@example(0.7)
def test_time_from_start_strictly_increasing_for_every_period(plan, period):
    msg = plan_to_setpoints(plan, period, "map", duration(0.0))
    ns = np.array([to_nanoseconds(p.time_from_start) for p in msg.points])
    assert np.all(np.diff(ns) > 0)
    assert ns[-1] * 1e-9 == pytest.approx(plan.t[-1], abs=1e-9)


def test_velocity_is_the_derivative_of_position(plan):
    fine = setpoint_arrays(plan, FINE)
    dt = np.diff(fine["t"])[:, None]
    p, v, a = fine["positions"], fine["velocities"], fine["accelerations"]
    trapezoid = np.abs(np.diff(p, axis=0) / dt - 0.5 * (v[1:] + v[:-1])).max(axis=0)
    assert np.all(trapezoid <= TRAPEZOID_TOL), trapezoid
    np.testing.assert_allclose(np.diff(v, axis=0), a[:-1] * dt, atol=1e-12)  # a = dv/dt
    # coarser periods sample the same motion: position and velocity as at FINE
    for period in (0.1, 0.5, 0.7, 2.0):
        coarse = setpoint_arrays(plan, period)
        for key in ("positions", "velocities"):
            for j in range(4):
                ref = np.interp(coarse["t"][:-1], fine["t"], fine[key][:, j])
                scale = np.abs(fine[key][:, j]).max()
                np.testing.assert_allclose(coarse[key][:-1, j], ref, atol=1e-3 * scale)
        np.testing.assert_allclose(np.diff(coarse["velocities"], axis=0),
                                   coarse["accelerations"][:-1] * np.diff(coarse["t"])[:, None],
                                   atol=1e-12)


def test_published_steering_rate_within_the_limit():
    """The nose-gear joint's velocity stays within aircraft.steering_rate_max where that limit
    binds (a PCHIP through the planned angles overshot the plan's own rate by 16 % here)."""
    limit = np.radians(8.0)  # the plan without it asks 10.3 deg/s
    plan = plan_route(KM, Params().replace("planner", end_speed=0.0).replace(
        "aircraft", steering_rate_max=limit))
    assert plan.summary["max_steering_rate_deg_s"] > 0.99 * 8.0  # the limit binds
    rate = setpoint_arrays(plan, FINE)["velocities"][:, 3]
    assert np.abs(rate).max() <= limit * (1 + LIMIT_TOL)


def test_plan_ends_at_rest(plan):
    last = plan_to_setpoints(plan, 0.5, "map", duration(0.0)).points[-1]
    assert list(last.velocities) == [0.0] * 4 and list(last.accelerations) == [0.0] * 4
    assert last.positions[0] == pytest.approx(plan.grid.s[-1])
    assert plan.v[-1] < 1e-3


def test_nonzero_end_speed_is_kept_when_asked():
    moving = plan_route(KM, Params().replace("planner", end_speed=0.5))
    last = plan_to_setpoints(moving, 0.5, "map", duration(0.0)).points[-1]
    assert last.velocities[0] == pytest.approx(0.5, rel=1e-4)


def test_setpoints_read_back_as_the_plans_values(plan):
    """What a consumer (the mock aircraft) reads from the setpoints is the plan's: time,
    path, speed, each wheel's torque and the steering angle, by value per point. The plan
    turns both ways, so its left and right torques differ (a swap would show)."""
    period = 0.5
    ref = setpoints_to_reference(plan_to_setpoints(plan, period, "map", duration(0.0)))
    out = resample(plan, period)
    assert np.abs(out["torque_left"] - out["torque_right"]).max() > 100.0  # N m
    np.testing.assert_allclose(ref.t, out["t"], atol=1e-9)
    np.testing.assert_allclose(ref.s, out["s"], rtol=1e-12)
    np.testing.assert_allclose(ref.v[:-1], out["v"][:-1], rtol=1e-12)
    np.testing.assert_allclose(ref.torque_l, out["torque_left"], rtol=1e-12)
    np.testing.assert_allclose(ref.torque_r, out["torque_right"], rtol=1e-12)
    np.testing.assert_allclose(ref.steering, out["steering_angle"], rtol=1e-12)


def test_steering_rate_is_resamples_but_the_last_at_rest(plan):
    """The nose-gear joint's velocity is plan.resample's steering rate at every sample; only
    the last, where the plan ends at rest, is set to 0 (as blended_steering has it after its
    last knot). Sampled at the time of the plan's fastest steering in its second half, the
    samples are the start, that time and the end, so the middle one is the second and the
    second-last at once, and the nose gear turns there."""
    late = plan.t > plan.t[-1] / 2
    k = np.flatnonzero(late)[np.argmax(np.abs(plan.steering_rate[late]))]
    period = plan.t[k]
    out, ref = setpoint_arrays(plan, period), resample(plan, period)
    assert out["t"].size == 3 and plan.v[-1] < 1e-3
    assert abs(ref["steering_rate"][1]) > 0.5 * abs(plan.steering_rate[k]) > np.radians(1.0)
    np.testing.assert_array_equal(out["velocities"][:-1, 3], ref["steering_rate"][:-1])
    assert out["velocities"][-1, 3] == ref["steering_rate"][-1] == 0.0
