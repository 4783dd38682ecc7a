"""mock_aircraft over DDS for online operation (issue 10): the simulated clock, pausing while
the planner plans, continuing a new plan of the same route, disturbance parameters.

The mock alone: these tests publish plan_status, setpoints and speed_profile themselves (or
run the planner without replanning)."""

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from conftest import ros_domain  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from lifecycle_msgs.msg import State  # noqa: E402
from nav_msgs.msg import Path as NavPath  # noqa: E402
from rclpy.lifecycle import LifecyclePublisher, TransitionCallbackReturn  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from test_mock_and_signals import KM, Loop, line_route  # noqa: E402

from taxi_planner.errors import InputError  # noqa: E402
from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.ros.convert import (  # noqa: E402
    LATCHED,
    plan_status,
    plan_to_setpoints,
    plan_to_speed_profile,
    route_to_path,
    to_nanoseconds,
)
from taxi_planner.ros.mock_aircraft_node import MockAircraftNode  # noqa: E402
from taxi_planner.ros.route_publisher_node import RoutePublisherNode  # noqa: E402
from taxi_planner.route.schedule import StartState  # noqa: E402

SLOT = 6


def _loop(planner_overrides=None, mock_overrides=()):
    loop = Loop(planner_overrides, mock_overrides, domain_slot=SLOT)
    loop.clock = []
    loop.probe.create_subscription(Clock, "/clock", loop.clock.append, QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    return loop


def _clock_s(loop) -> float:
    return to_nanoseconds(loop.clock[-1].clock) * 1e-9


def _spin_for(loop, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        loop.ex.spin_once(timeout_sec=0.02)


def _say(loop, header, state):
    loop.publish("plan_status", plan_status(header, state, DiagnosticStatus.OK, state))


def test_clock_runs_idle_and_stands_still_while_planning():
    loop = _loop(mock_overrides=[Parameter("time_scale", value=50.0),
                                 Parameter("pause_while_planning", value=True)])
    try:
        wall = time.time()
        loop.spin_until(lambda: len(loop.clock) > 5, 30, "/clock")
        assert abs(_clock_s(loop) - wall) < 5.0  # it starts at the wall clock's time
        _spin_for(loop, 0.3)
        assert _clock_s(loop) == to_nanoseconds(loop.clock[0].clock) * 1e-9  # no planner yet
        header = Header(frame_id="map", stamp=loop.probe.get_clock().now().to_msg())
        _say(loop, header, "planned")
        loop.spin_until(lambda: not loop.mock.paused(), 10, "the mock to see 'planned'")
        t0, w0 = _clock_s(loop), time.monotonic()
        _spin_for(loop, 1.0)
        rate = (_clock_s(loop) - t0) / (time.monotonic() - w0)
        assert 2.0 < rate <= 50.0 * 1.05  # idle, at most time_scale x the wall clock
        _say(loop, header, "replanning")
        loop.spin_until(loop.mock.paused, 10, "the mock to see 'replanning'")
        _spin_for(loop, 0.2)
        frozen = _clock_s(loop)
        _spin_for(loop, 0.5)
        assert _clock_s(loop) == frozen
        _say(loop, header, "planned")
        loop.spin_until(lambda: _clock_s(loop) > frozen + 2.0, 10, "the clock to go on")
        # a route the planner has not answered yet: the world waits for it
        loop.publish("route", route_to_path(KM, "map", loop.probe.get_clock().now().to_msg()))
        loop.spin_until(loop.mock.paused, 10, "the mock to wait for the new route's plan")
    finally:
        loop.close()


def _publish(loop, plan, route_header, stamp):
    loop.publish("setpoints", plan_to_setpoints(plan, 0.5, "map", stamp))
    loop.publish("speed_profile", plan_to_speed_profile(plan, route_header, stamp))


@pytest.fixture(scope="module")
def km_plan():
    return plan_route(KM, Params().replace("planner", end_speed=0.0))


def test_a_new_plan_of_the_same_route_is_continued(km_plan):
    """Mid-run, a replan from the aircraft's state (stamped with the state's sim time, the
    world paused while it is solved): the aircraft drives on from where it is, no restart."""
    loop = _loop(mock_overrides=[Parameter("time_scale", value=200.0),
                                 Parameter("pause_while_planning", value=True),
                                 Parameter("derate_time", value=20.0),
                                 Parameter("derate_factor", value=0.8)])
    try:
        header = Header(frame_id="map", stamp=loop.probe.get_clock().now().to_msg())
        loop.publish("route", route_to_path(KM, "map", header.stamp))
        _say(loop, header, "planning")
        loop.spin_until(loop.mock.paused, 10, "pause")
        _publish(loop, km_plan, header, loop.mock.sim_stamp())
        _say(loop, header, "planned")
        loop.spin_until(lambda: loop.got["status"] and float(
            loop.values().get("along_track_s_m", 0)) > 250, 60, "s > 250 m")
        _say(loop, header, "replanning")
        loop.spin_until(loop.mock.paused, 10, "pause for the replan")
        mock = loop.mock.mock
        t_switch, s0 = mock.time, mock.route_s
        replan = plan_route(KM, km_plan.params, start=StartState(
            s=s0, speed=math.hypot(mock.state.vx, mock.state.vy)))
        _publish(loop, replan, header, loop.mock.sim_stamp())
        _say(loop, header, "planned")
        loop.spin_until(loop.arrived, 120, "arrival")
        v = loop.values()
        assert v["plans"] == "2"
        assert float(v["travel_time_s"]) == pytest.approx(
            t_switch + replan.summary["travel_time_s"], rel=0.02)
        assert float(v["final_position_error_m"]) < 5.0
        assert float(v["max_cross_track_error_m"]) < 1.5
        assert float(v["torque_limit_nm"]) == pytest.approx(0.8 * Params().motor.torque_max)
        odom = loop.got["odom"]
        x = np.array([m.pose.pose.position.x for m in odom])
        speed = np.array([m.twist.twist.linear.x for m in odom])
        stamps = np.array([to_nanoseconds(m.header.stamp) for m in odom])
        assert np.all(np.diff(stamps) > 0)  # sim time, never back
        assert np.all(np.diff(x)[: int(np.argmax(x))] > -0.5)  # no jump back to the start
        # continuous through the switch: within what the motors can do (the probe's queue
        # drops messages at this time scale, so rates between the messages it got)
        assert np.max(np.abs(np.diff(speed)) / (np.diff(stamps) * 1e-9)) < 1.0
    finally:
        loop.close()


def test_a_plan_of_a_new_route_restarts(km_plan):
    loop = _loop(mock_overrides=[Parameter("time_scale", value=200.0)])
    try:
        a = Header(frame_id="map", stamp=loop.probe.get_clock().now().to_msg())
        loop.publish("route", route_to_path(KM, "map", a.stamp))
        _publish(loop, km_plan, a, loop.mock.sim_stamp())
        loop.spin_until(lambda: loop.got["status"] and float(
            loop.values().get("along_track_s_m", 0)) > 200, 60, "s > 200 m")
        before = loop.mock.mock
        b = Header(frame_id="map", stamp=loop.probe.get_clock().now().to_msg())
        loop.publish("route", route_to_path(KM, "map", b.stamp))
        _publish(loop, km_plan, b, loop.mock.sim_stamp())
        loop.spin_until(lambda: loop.mock._driving.stamp == b.stamp, 30, "the new plan")
        after = loop.mock.mock
        assert after is not before and after.plans == 1
        assert after.time < before.time and after.route_s < before.route_s - 100.0
    finally:
        loop.close()


def test_hold_without_replanning_arrives_late():
    """The planner plans once; ground control holds the aircraft 20 s at s = 300 m."""
    loop = _loop(planner_overrides=[], mock_overrides=[
        Parameter("hold_s", value=300), Parameter("hold_duration", value=20.0)])
    try:
        loop.publish("route", route_to_path(line_route(600.0), "map",
                                            loop.probe.get_clock().now().to_msg()))
        loop.spin_until(loop.arrived, what="arrival")
        planned = loop.nodes[0]._plan.summary["travel_time_s"]
        v = loop.values()
        assert float(v["hold_released_s"]) - float(v["hold_started_s"]) == pytest.approx(
            20.0, abs=0.011)
        assert abs(float(v["hold_stopped_at_m"]) - 300.0) < 1.0
        assert 20.0 <= float(v["travel_time_s"]) - planned <= 45.0
    finally:
        loop.close()


def test_held_state_and_a_hold_ordered_by_parameter(km_plan):
    """ros2 param set hold_s mid-run: the aircraft stops there and reports 'held'."""
    loop = _loop(mock_overrides=[Parameter("time_scale", value=200.0)])
    try:
        header = Header(frame_id="map", stamp=loop.probe.get_clock().now().to_msg())
        loop.publish("route", route_to_path(KM, "map", header.stamp))
        _publish(loop, km_plan, header, loop.mock.sim_stamp())
        loop.spin_until(lambda: loop.got["status"] and loop.values()["state"] == "driving",
                        30, "driving")
        assert loop.mock.set_parameters([Parameter("hold_duration", value=1e5),
                                         Parameter("hold_s", value=150.0)])[0].successful
        loop.spin_until(lambda: loop.values()["state"] == "held", 60, "held")
        v = loop.values()
        assert abs(float(v["hold_stopped_at_m"]) - 150.0) < 1.0
        assert v["hold_state"] == "held" and v["hold_released_s"] == "None"
        assert loop.got["status"][-1].status[0].level == DiagnosticStatus.OK
    finally:
        loop.close()


def test_bad_disturbance_parameters_are_refused():
    loop = _loop()
    try:
        node = loop.mock
        for name, value, text in (("hold_duration", -1.0, "hold_duration = -1.0 must be"),
                                  ("derate_factor", 1.5, "derate_factor = 1.5 must be in"),
                                  ("hold_s", "soon", "hold_s = 'soon' must be a finite"),
                                  ("resistive_force", math.nan, "resistive_force = nan")):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and result.reason.startswith(text)
        assert node.set_parameters([Parameter("hold_s", value=120)])[0].successful
        assert node.disturbances.hold_s == 120.0
        assert node.set_parameters([Parameter("hold_s", value="null")])[0].successful
        assert node.disturbances.hold_s is None
        with pytest.raises(InputError, match="derate_factor = 0"):
            MockAircraftNode(context=loop.ctx, parameter_overrides=[
                Parameter("derate_factor", value=0.0)])
    finally:
        loop.close()


def test_mock_script_bad_parameter_exits_2():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(ros_domain(SLOT)))
    proc = subprocess.run([str(Path(sys.executable).parent / "mock_aircraft"), "--ros-args",
                           "-p", "hold_duration:=-3.0"], capture_output=True, text=True,
                          env=env, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "error: hold_duration = -3.0 must be a finite number >= 0 s"]


def test_route_message_carries_the_deadline_on_the_last_pose():
    from builtin_interfaces.msg import Time

    from taxi_planner.ros.route_publisher_node import check_arrive_by, route_message

    stamp = Time(sec=1000, nanosec=900_000_000)
    msg = route_message(KM, "map", stamp, 600.25)
    assert to_nanoseconds(msg.header.stamp) == to_nanoseconds(stamp)
    assert [to_nanoseconds(p.header.stamp) for p in msg.poses[:-1]] == [0] * 3
    assert to_nanoseconds(msg.poses[-1].header.stamp) == 1601_150_000_000
    assert all(p.header.frame_id == "map" for p in msg.poses)
    plain = route_message(KM, "map", stamp)
    assert [to_nanoseconds(p.header.stamp) for p in plain.poses] == [0] * 4
    for bad in (0.0, -3.0, math.inf, "soon"):
        with pytest.raises(InputError, match="arrive_by = .* must be a positive number"):
            check_arrive_by(bad)


# lifecycle (as the planner's, test_planner_node::test_lifecycle_configure_activate_deactivate)
def _counts(loop) -> dict[str, int]:
    return {**{k: len(v) for k, v in loop.got.items()}, "clock": len(loop.clock)}


def _quiet(loop, seconds=1.0) -> None:
    """Nothing at all is published on the mock's topics for `seconds`."""
    before = _counts(loop)
    _spin_for(loop, seconds)
    assert _counts(loop) == before


def _serving(node, active: bool) -> None:
    """The lifecycle publishers enabled, the tick running and the inputs subscribed exactly
    while active."""
    pubs = node._pub
    assert len(pubs) == 7 and all(isinstance(p, LifecyclePublisher) for p in pubs.values())
    assert all(p.is_activated == active for p in pubs.values())
    assert node._timer is not None and node._timer.is_canceled() != active
    assert (node._sub is not None) == active


def test_mock_lifecycle(km_plan):
    loop = _loop(mock_overrides=[Parameter("autostart", value=False),
                                 Parameter("time_scale", value=5.0),
                                 Parameter("derate_factor", value=0.0)])
    try:
        node = loop.mock
        assert node._state_machine.current_state[0] == State.PRIMARY_STATE_UNCONFIGURED
        assert node._pub == {} and node._timer is None and node._sub is None
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE  # derate_factor
        assert node._configure_error.startswith("derate_factor = 0 must be in (0, 1]")
        assert node.set_parameters([Parameter("derate_factor", value=1.0)])[0].successful
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        _serving(node, active=False)
        header = Header(frame_id="map", stamp=loop.probe.get_clock().now().to_msg())
        loop.publish("route", route_to_path(KM, "map", header.stamp))
        _publish(loop, km_plan, header, node.sim_stamp())
        _quiet(loop)  # configured: no clock, no run (the latched plan waits)
        assert node.mock is None and node.sim_nanoseconds() == node._epoch_ns
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        _serving(node, active=True)
        loop.spin_until(lambda: all(_counts(loop).values()), 30, "every topic")  # the plan
        run = node.mock
        assert run is not None and loop.values()["state"] == "driving"
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        _serving(node, active=False)
        _spin_for(loop, 0.2)  # what was in flight
        stopped, t = node.sim_nanoseconds(), run.time
        _quiet(loop)
        assert node.sim_nanoseconds() == stopped and run.time == t  # the world stands still
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        _serving(node, active=True)
        loop.spin_until(lambda: run.time > t + 1.0, 30, "the run to go on")
        assert node.mock is run  # the same run, continued: the latched plan came again
        assert to_nanoseconds(loop.clock[-1].clock) >= stopped  # never back
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert node._pub == {} and node._timer is None and node.mock is None
    finally:
        loop.close()


def test_route_publisher_lifecycle():
    loop = _loop()
    try:
        routes: list = []
        loop.probe.create_subscription(NavPath, "route", routes.append, LATCHED)
        bad = RoutePublisherNode("missing.csv", context=loop.ctx,
                                 parameter_overrides=[Parameter("autostart", value=False)])
        assert bad.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert bad._publisher is None and bad._configure_error.startswith("missing.csv")
        bad.destroy_node()
        with pytest.raises(InputError, match="^missing.csv"):  # autostart: at construction
            RoutePublisherNode("missing.csv", context=loop.ctx)
        node = RoutePublisherNode("reference", arrive_by=600.0, context=loop.ctx,
                                  parameter_overrides=[Parameter("autostart", value=False)])
        loop.nodes.append(node)
        loop.ex.add_node(node)
        assert node._publisher is None
        _spin_for(loop, 1.0)
        assert routes == []
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert isinstance(node.publisher, LifecyclePublisher) and not node.publisher.is_activated
        assert len(node.message.poses) == node.route.x.size
        _spin_for(loop, 1.0)
        assert routes == []  # configured: not published
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert node.publisher.is_activated
        loop.spin_until(lambda: routes, 10, "the route")
        assert routes[0].header == node.message.header and routes[0].poses == node.message.poses
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert not node.publisher.is_activated
        node.publisher.publish(node.message)  # dropped: inactive
        _spin_for(loop, 1.0)
        assert len(routes) == 1
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        loop.spin_until(lambda: len(routes) == 2, 10, "the route again")
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert node._publisher is None and node._message is None and node._route is None
        with pytest.raises(AssertionError, match="from configure to cleanup"):
            node.publisher  # noqa: B018
    finally:
        loop.close()
