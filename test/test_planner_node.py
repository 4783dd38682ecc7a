"""The planner node over real DDS, in-process: interface, validation and robustness."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Path  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from taxi_planner.ros.convert import JOINTS, route_to_path  # noqa: E402
from taxi_planner.ros.planner_node import LATCHED, PlannerNode  # noqa: E402
from taxi_planner.route.load import RouteInput, load_route  # noqa: E402

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


@pytest.fixture()
def ros(request):
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    planner = PlannerNode(context=ctx)
    probe = rclpy.create_node("probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(planner)
    ex.add_node(probe)
    got = {"setpoints": [], "status": [], "profile": []}
    probe.create_subscription(JointTrajectory, "setpoints", got["setpoints"].append, LATCHED)
    probe.create_subscription(DiagnosticArray, "plan_status", got["status"].append, LATCHED)
    probe.create_subscription(Path, "speed_profile", got["profile"].append, LATCHED)
    pub = probe.create_publisher(Path, "route", LATCHED)
    yield ex, planner, probe, pub, got
    ex.shutdown()
    planner.destroy_node()
    probe.destroy_node()
    rclpy.shutdown(context=ctx)


def spin_until(ex, cond, timeout=60.0, what="condition"):
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        ex.spin_once(timeout_sec=0.05)


def line(length=300.0, n=4):
    return RouteInput(np.linspace(0, length, n), np.zeros(n), "line")


def test_plans_route_with_joint_layout(ros):
    ex, planner, probe, pub, got = ros
    pub.publish(route_to_path(load_route("reference"), "map", probe.get_clock().now().to_msg()))
    spin_until(ex, lambda: got["setpoints"] and got["status"] and got["profile"],
               what="setpoints, plan_status and speed_profile")
    traj = got["setpoints"][-1]
    assert list(traj.joint_names) == list(JOINTS)
    t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in traj.points])
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t)[:-1], 0.5, atol=1e-6)
    for p in traj.points:
        for fld in (p.positions, p.velocities, p.accelerations, p.effort):
            assert len(fld) == len(JOINTS)
    st = got["status"][-1].status[0]
    assert st.level == DiagnosticStatus.OK
    kv = {k.key: k.value for k in st.values}
    assert {"travel_time_s", "fuel_kg", "fuel_idle_kg", "fuel_drive_kg", "heat_left",
            "heat_right", "max_motor_power_w", "solve_time_ms", "n_points", "epsilon",
            "heat_limit"} == set(kv)
    assert float(kv["travel_time_s"]) == pytest.approx(t[-1], abs=1e-6)
    assert len(got["profile"][-1].poses) == int(kv["n_points"])


def test_parameters_validated_and_replan_on_change(ros):
    ex, planner, probe, pub, got = ros
    bad = planner.set_parameters([Parameter("aircraft.mass", value=-1.0)])[0]
    assert not bad.successful and "aircraft.mass" in bad.reason
    bad = planner.set_parameters([Parameter("planner.ds_curve", value=50.0)])[0]
    assert not bad.successful and "ds_curve" in bad.reason
    desc = planner.describe_parameter("aircraft.mass")
    assert desc.floating_point_range and "kg" in desc.description
    pub.publish(route_to_path(line(), "map", probe.get_clock().now().to_msg()))
    spin_until(ex, lambda: len(got["status"]) >= 1, what="first plan")
    first = float({k.key: k.value for k in got["status"][-1].status[0].values}["travel_time_s"])
    ok = planner.set_parameters([Parameter("motor.torque_max", value=6000.0)])[0]
    assert ok.successful
    spin_until(ex, lambda: len(got["status"]) >= 2, what="re-plan after parameter change")
    second = float({k.key: k.value for k in got["status"][-1].status[0].values}["travel_time_s"])
    assert second > first * 1.05


@pytest.mark.parametrize("xy,frame,needle", [
    ([], "map", "no poses"),
    ([(0.0, 0.0)], "map", "at least 2"),
    ([(0.0, 0.0), (float("nan"), 1.0)], "map", "not finite"),
    ([(5.0, 5.0)] * 4, "map", "identical"),
    ([(0.0, 0.0), (500.0, 0.0), (0.0, 1.0)], "map", "reversal"),  # not near an end
    ([(0.0, 0.0), (300.0, 0.0)], "odom", "frame_id"),
])
def test_bad_route_gives_error_then_good_route_plans(ros, xy, frame, needle):
    ex, planner, probe, pub, got = ros
    xs = np.array([p[0] for p in xy]) if xy else np.zeros(0)
    ys = np.array([p[1] for p in xy]) if xy else np.zeros(0)
    msg = route_to_path(RouteInput(xs, ys, "bad"), frame, probe.get_clock().now().to_msg())
    pub.publish(msg)
    spin_until(ex, lambda: got["status"], what="ERROR status")
    st = got["status"][-1].status[0]
    assert st.level == DiagnosticStatus.ERROR and needle in st.message
    pub.publish(route_to_path(line(), "map", probe.get_clock().now().to_msg()))
    spin_until(ex, lambda: got["status"][-1].status[0].level == DiagnosticStatus.OK,
               what="OK status for the good route after a bad one")
    assert got["setpoints"]


def test_newer_route_supersedes(ros):
    ex, planner, probe, pub, got = ros
    pub.publish(route_to_path(load_route("reference"), "map", probe.get_clock().now().to_msg()))
    pub.publish(route_to_path(line(500.0), "map", probe.get_clock().now().to_msg()))
    spin_until(ex, lambda: got["status"], what="a plan")
    time.sleep(1.5)
    for _ in range(40):
        ex.spin_once(timeout_sec=0.05)
    last = got["setpoints"][-1].points[-1].positions[0]
    assert last == pytest.approx(500.0, abs=1e-6)
