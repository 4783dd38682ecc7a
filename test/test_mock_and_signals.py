"""mock_aircraft's topics over DDS, and the console scripts' --ros-args and SIGINT."""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from conftest import ros_domain  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Temperature  # noqa: E402
from std_msgs.msg import Float64, Header  # noqa: E402
from visualization_msgs.msg import Marker  # noqa: E402

from taxi_planner.params import Params  # noqa: E402
from taxi_planner.plan import plan_route  # noqa: E402
from taxi_planner.ros.convert import (  # noqa: E402
    LATCHED,
    plan_to_setpoints,
    plan_to_speed_profile,
    route_to_path,
)
from taxi_planner.ros.mock_aircraft_node import MockAircraftNode  # noqa: E402
from taxi_planner.ros.planner_node import PlannerNode  # noqa: E402
from taxi_planner.route.load import RouteInput  # noqa: E402

KM = RouteInput(np.array([0.0, 400.0, 400.0, 700.0]), np.array([0.0, 0.0, 300.0, 300.0]), "km")


class Loop:
    """planner (optional) + mock_aircraft + probe on a private domain."""

    def __init__(self, planner_overrides=None, mock_overrides=(), domain_slot=3):
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=ros_domain(domain_slot))
        self.nodes = []
        if planner_overrides is not None:
            self.nodes.append(PlannerNode(context=self.ctx, parameter_overrides=planner_overrides))
        self.mock = MockAircraftNode(context=self.ctx, parameter_overrides=[
            Parameter("time_scale", value=1000.0), *mock_overrides])
        self.probe = rclpy.create_node("probe", context=self.ctx)
        self.nodes += [self.mock, self.probe]
        self.ex = SingleThreadedExecutor(context=self.ctx)
        for n in self.nodes:
            self.ex.add_node(n)
        self.got = {k: [] for k in ("odom", "left", "right", "fuel", "status", "marker")}
        p = self.probe
        p.create_subscription(Odometry, "odom", self.got["odom"].append, 10)
        p.create_subscription(Temperature, "motor_temperature/left", self.got["left"].append, 10)
        p.create_subscription(Temperature, "motor_temperature/right", self.got["right"].append,
                              10)
        p.create_subscription(Float64, "fuel_used", self.got["fuel"].append, 10)
        p.create_subscription(DiagnosticArray, "tracking_status", self.got["status"].append,
                              LATCHED)
        p.create_subscription(Marker, "aircraft_marker", self.got["marker"].append, 10)
        self.pubs = {}

    def publish(self, topic, msg):
        if topic not in self.pubs:
            self.pubs[topic] = self.probe.create_publisher(type(msg), topic, LATCHED)
        self.pubs[topic].publish(msg)

    def values(self):
        return {k.key: k.value for k in self.got["status"][-1].status[0].values}

    def spin_until(self, cond, timeout=120.0, what="condition"):
        end = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < end, f"timed out after {timeout} s waiting for {what}"
            self.ex.spin_once(timeout_sec=0.05)

    def arrived(self):
        return bool(self.got["status"]) and self.values().get("arrived") == "True"

    def close(self):
        self.ex.shutdown()
        for n in self.nodes:
            n.destroy_node()
        rclpy.shutdown(context=self.ctx)


def line_route(length=300.0):
    return RouteInput(np.linspace(0, length, 4), np.zeros(4), "line")


def test_mock_aircraft_topics():
    loop = Loop(planner_overrides=[])
    try:
        loop.publish("route", route_to_path(line_route(), "map",
                                            loop.probe.get_clock().now().to_msg()))
        loop.spin_until(loop.arrived, what="arrival")
        for _ in range(20):
            loop.ex.spin_once(timeout_sec=0.02)
        got = loop.got
        assert got["odom"] and got["odom"][-1].header.frame_id == "map"
        assert got["odom"][-1].pose.pose.position.x == pytest.approx(300.0, abs=5.0)
        assert got["left"] and got["right"]
        assert got["right"][-1].temperature > loop.mock.get_parameter(
            "motor.ambient_temperature").value
        assert got["fuel"][-1].data > 0
        assert got["marker"] and got["marker"][-1].type == Marker.ARROW
        values = loop.values()
        assert {"cross_track_error_m", "along_track_error_m", "arrived", "route_stamp",
                "setpoints_stamp"} <= set(values)
        assert loop.got["status"][-1].status[0].level == DiagnosticStatus.OK
    finally:
        loop.close()


def test_each_temperature_topic_carries_its_motors_value():
    """motor_temperature/left is the left motor's: set apart mid-run (61 and 83 degC) on a
    straight, where both motors heat alike and the gap only cools by eq. (13), the right
    one stays the hotter by at most the 22 K set."""
    loop = Loop(planner_overrides=[], mock_overrides=[Parameter("time_scale", value=20.0)])
    try:
        got = loop.got
        loop.publish("route", route_to_path(line_route(), "map",
                                            loop.probe.get_clock().now().to_msg()))
        loop.spin_until(lambda: loop.mock.mock is not None and len(got["odom"]) > 5, 60,
                        "the mock driving")
        loop.mock.mock.state = dataclasses.replace(loop.mock.mock.state, theta_l=61.0,
                                                   theta_r=83.0)
        loop.spin_until(lambda: got["left"][-1].temperature > 40.0
                        and got["right"][-1].temperature > 40.0, 30,
                        "temperatures after the change")
        gap = got["right"][-1].temperature - got["left"][-1].temperature
        assert 15.0 < gap <= 22.0, gap
    finally:
        loop.close()


def test_mock_follows_the_published_geometry():
    """planner.max_deviation set on the planner only: the mock drives the planner's path."""
    loop = Loop(planner_overrides=[Parameter("planner.max_deviation", value=2.0)])
    try:
        loop.publish("route", route_to_path(KM, "map", loop.probe.get_clock().now().to_msg()))
        loop.spin_until(loop.arrived, what="arrival")
        values = loop.values()
        plan_time = loop.nodes[0]._plan.summary["travel_time_s"]
        assert float(values["travel_time_s"]) == pytest.approx(plan_time, rel=0.02)
        # the two smoothings differ by 4.2 m; 1.5 m is the closed-loop tolerance
        assert float(values["max_cross_track_error_m"]) < 1.5
        assert loop.got["status"][-1].status[0].level == DiagnosticStatus.OK
    finally:
        loop.close()


@pytest.fixture(scope="module")
def km_plan():
    return plan_route(KM, Params().replace("planner", end_speed=0.0))


def _publish_plan(loop, plan, route_stamp, steering_bias=0.0):
    now = loop.probe.get_clock().now().to_msg()
    setpoints = plan_to_setpoints(plan, 0.5, "map", now)
    for p in setpoints.points:
        p.positions[3] += steering_bias
    loop.publish("setpoints", setpoints)
    loop.publish("speed_profile", plan_to_speed_profile(
        plan, Header(frame_id="map", stamp=route_stamp), now))


def test_mock_reports_setpoints_for_another_route(km_plan):
    loop = Loop()
    try:
        a = loop.probe.get_clock().now().to_msg()
        loop.publish("route", route_to_path(line_route(), "map",
                                            loop.probe.get_clock().now().to_msg()))
        _publish_plan(loop, km_plan, a)
        loop.spin_until(lambda: loop.got["status"] and loop.got["status"][-1].status[0].level
                        == DiagnosticStatus.ERROR, 30, "ERROR for a plan of another route")
        assert "another route" in loop.got["status"][-1].status[0].message
    finally:
        loop.close()


def test_mock_reports_divergence(km_plan):
    loop = Loop(mock_overrides=[Parameter("max_cross_track_error", value=1.0)])
    try:
        stamp = loop.probe.get_clock().now().to_msg()
        loop.publish("route", route_to_path(KM, "map", stamp))
        _publish_plan(loop, km_plan, stamp, steering_bias=0.3)
        loop.spin_until(lambda: loop.got["status"] and loop.got["status"][-1].status[0].level
                        == DiagnosticStatus.ERROR, 60, "ERROR on divergence")
        assert "diverged: cross-track" in loop.got["status"][-1].status[0].message
    finally:
        loop.close()


def test_planner_script_ros_args_and_sigint():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_DOMAIN_ID=str(ros_domain(4)), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [str(Path(sys.executable).parent / "planner"), "--ros-args", "-p", "output_period:=0.25",
         "-p", "aircraft.mass:=70000"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env=env)
    try:
        line, end = "", time.monotonic() + 60
        while "ready" not in line:
            assert time.monotonic() < end, "planner did not start within 60 s"
            line = proc.stdout.readline()
        assert "output_period 0.25 s" in line
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=5)
        assert time.monotonic() - t0 < 1.0
        assert code == 0
        assert "Traceback" not in proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()
