"""The planner node over real DDS, in-process: interface, lifecycle, validation, robustness."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from builtin_interfaces.msg import Time  # noqa: E402
from conftest import ros_domain  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from lifecycle_msgs.msg import State  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.lifecycle import LifecyclePublisher, TransitionCallbackReturn  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from taxi_planner.errors import InputError  # noqa: E402
from taxi_planner.ros.convert import (  # noqa: E402
    JOINTS,
    LATCHED,
    VOLATILE,
    route_to_path,
    to_nanoseconds,
    valid_motor_temperature,
)
from taxi_planner.ros.planner_node import PlannerNode  # noqa: E402
from taxi_planner.route.load import RouteInput, load_route  # noqa: E402

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
HISTORY = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)  # keeps every status
KM = RouteInput(np.array([0.0, 400.0, 400.0, 700.0]), np.array([0.0, 0.0, 300.0, 300.0]), "km")


class Ros:
    """A planner and a probe node on a private domain; `got` collects what the probe hears."""

    def __init__(self, overrides=(), domain_slot=1):
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=ros_domain(domain_slot))
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.probe = rclpy.create_node("probe", context=self.ctx)
        self.ex.add_node(self.probe)
        self.planner = None
        self.got = {k: [] for k in ("setpoints", "status", "profile", "markers", "diagnostics")}
        for kind, topic, key, qos in (
                (JointTrajectory, "setpoints", "setpoints", LATCHED),
                (DiagnosticArray, "plan_status", "status", HISTORY),
                (Path, "speed_profile", "profile", LATCHED),
                (MarkerArray, "plan_markers", "markers", LATCHED),
                (DiagnosticArray, "/diagnostics", "diagnostics", VOLATILE)):
            self.probe.create_subscription(kind, topic, self.got[key].append, qos)
        self.pub = self.probe.create_publisher(Path, "route", LATCHED)
        self.start(overrides)

    def start(self, overrides=()):
        self.planner = PlannerNode(context=self.ctx, parameter_overrides=list(overrides))
        self.ex.add_node(self.planner)

    def route(self, route: RouteInput, frame="map") -> Path:
        msg = route_to_path(route, frame, self.probe.get_clock().now().to_msg())
        self.pub.publish(msg)
        return msg

    def spin_until(self, cond, timeout=120.0, what="condition"):
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}")
            self.ex.spin_once(timeout_sec=0.05)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)

    def states(self):
        return [values(m)["state"] for m in self.got["status"]]

    def wait_state(self, state, count=1, timeout=120.0):
        self.spin_until(lambda: self.states().count(state) >= count, timeout, f"state {state}")
        return [m for m in self.got["status"] if values(m)["state"] == state][count - 1]

    def close(self):
        self.ex.shutdown()
        if self.planner is not None:
            self.planner.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.fixture()
def ros():
    env = Ros()
    yield env
    env.close()


def values(msg) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


def times(traj) -> np.ndarray:
    return np.array([to_nanoseconds(p.time_from_start) * 1e-9 for p in traj.points])


def line(length=300.0, n=4):
    return RouteInput(np.linspace(0, length, n), np.zeros(n), "line")


def same_header(a, b) -> bool:
    return a.frame_id == b.frame_id and to_nanoseconds(a.stamp) == to_nanoseconds(b.stamp)


def test_plans_route_with_joint_layout_header_echo_and_end_at_rest(ros):
    route = ros.route(KM)
    received = ros.probe.get_clock().now()
    status = ros.wait_state("planned")
    ros.spin_for(0.3)
    traj, profile = ros.got["setpoints"][-1], ros.got["profile"][-1]
    assert list(traj.joint_names) == list(JOINTS)
    t = times(traj)
    assert np.all(np.diff(t) > 0)
    np.testing.assert_allclose(np.diff(t)[:-1], 0.5, atol=1e-9)
    for p in traj.points:
        for fld in (p.positions, p.velocities, p.accelerations, p.effort):
            assert len(fld) == len(JOINTS)
    # ends at rest (planner.end_speed defaults to 0 on the node)
    assert list(traj.points[-1].velocities) == [0.0] * 4
    assert list(traj.points[-1].accelerations) == [0.0] * 4
    assert traj.points[-1].positions[0] == pytest.approx(profile_length(profile), rel=1e-3)
    # the route's header is echoed; setpoints are stamped at publication, after the solve
    assert same_header(status.header, route.header) and same_header(profile.header, route.header)
    assert to_nanoseconds(traj.header.stamp) > to_nanoseconds(received.to_msg())
    assert to_nanoseconds(traj.header.stamp) == to_nanoseconds(profile.poses[0].header.stamp)
    kv = values(status)
    assert kv["setpoints_stamp"] == f"{traj.header.stamp.sec}.{traj.header.stamp.nanosec:09d}"
    assert {"travel_time_s", "fuel_kg", "fuel_idle_kg", "fuel_drive_kg", "heat_left",
            "heat_right", "max_motor_power_w", "solve_time_ms", "latency_ms", "n_points",
            "epsilon", "heat_limit", "state", "route_stamp", "route_frame_id"} <= set(kv)
    assert float(kv["latency_ms"]) > float(kv["solve_time_ms"]) > 0
    assert float(kv["travel_time_s"]) == pytest.approx(t[-1], abs=1e-6)
    assert len(profile.poses) == int(kv["n_points"])
    # markers: the path coloured by speed, two corners with their labels
    markers = ros.got["markers"][-1].markers
    path = next(m for m in markers if m.type == Marker.LINE_STRIP)
    assert len(path.points) == len(path.colors) == int(kv["n_points"])
    assert len({(c.r, c.g) for c in path.colors}) > 10
    labels = [m.text for m in markers if m.type == Marker.TEXT_VIEW_FACING]
    assert len(labels) == 2 and all("limit" in x and "R " in x for x in labels)
    # /diagnostics carries the same status
    ros.spin_until(lambda: any(values(m).get("state") == "planned"
                               for m in ros.got["diagnostics"]), what="/diagnostics")


def profile_length(profile) -> float:
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in profile.poses])
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))


def test_parameters_validated_and_replan_on_change(ros):
    planner = ros.planner
    bad = planner.set_parameters([Parameter("aircraft.mass", value=-1.0)])[0]
    assert not bad.successful and "aircraft.mass" in bad.reason
    bad = planner.set_parameters([Parameter("planner.ds_curve", value=50.0)])[0]
    assert not bad.successful and "ds_curve" in bad.reason
    desc = planner.describe_parameter("aircraft.mass")
    assert desc.floating_point_range and "kg" in desc.description
    ros.route(line())
    first = float(values(ros.wait_state("planned"))["travel_time_s"])
    assert planner.set_parameters([Parameter("motor.torque_max", value=6000.0)])[0].successful
    second = float(values(ros.wait_state("planned", 2))["travel_time_s"])
    assert second > first * 1.05


def test_integer_for_a_double_parameter_is_accepted():
    env = Ros([Parameter("aircraft.mass", value=70000)])
    try:
        assert env.planner.get_parameter("aircraft.mass").value == 70000.0
        ok = env.planner.set_parameters([Parameter("aircraft.mass", value=71000)])[0]
        assert ok.successful, ok.reason
        value = env.planner.get_parameter("aircraft.mass")
        assert value.type_ == Parameter.Type.DOUBLE and value.value == 71000.0
    finally:
        env.close()


def test_unchanged_or_unused_parameter_does_not_resolve(ros):
    ros.route(line())
    ros.wait_state("planned")
    planner = ros.planner
    torque = planner.get_parameter("motor.torque_max").value
    assert planner.set_parameters([Parameter("motor.torque_max", value=torque)])[0].successful
    assert planner.set_parameters([Parameter("use_sim_time", value=False)])[0].successful
    ros.spin_for(1.0)
    assert ros.states().count("planning") == 1
    # output_period only re-publishes the plan at the new period, without a solve
    n = len(ros.got["setpoints"])
    assert planner.set_parameters([Parameter("output_period", value=0.25)])[0].successful
    ros.spin_until(lambda: len(ros.got["setpoints"]) > n, what="re-published setpoints")
    assert np.diff(times(ros.got["setpoints"][-1]))[0] == pytest.approx(0.25)
    assert ros.states().count("planning") == 1


def test_empty_frame_id_is_rejected(ros):
    result = ros.planner.set_parameters([Parameter("frame_id", value="")])[0]
    assert not result.successful and "frame_id" in result.reason
    with pytest.raises(InputError, match="frame_id"):
        PlannerNode(context=ros.ctx, parameter_overrides=[Parameter("frame_id", value="")])


@pytest.mark.parametrize("xy,frame,needle", [
    ([], "map", "no poses"),
    ([(0.0, 0.0)], "map", "at least 2"),
    ([(0.0, 0.0), (float("nan"), 1.0)], "map", "not finite"),
    ([(5.0, 5.0)] * 4, "map", "identical"),
    ([(0.0, 0.0), (500.0, 0.0), (0.0, 1.0)], "map", "reversal"),  # not near an end
    ([(0.0, 0.0), (300.0, 0.0)], "odom", "frame_id"),
])
def test_bad_route_gives_error_then_good_route_plans(ros, xy, frame, needle):
    xs = np.array([p[0] for p in xy]) if xy else np.zeros(0)
    ys = np.array([p[1] for p in xy]) if xy else np.zeros(0)
    ros.route(RouteInput(xs, ys, "bad"), frame)
    ros.spin_until(lambda: ros.got["status"] and ros.got["status"][-1].status[0].level
                   == DiagnosticStatus.ERROR, what="ERROR status")
    assert needle in ros.got["status"][-1].status[0].message
    ros.route(line())
    ros.wait_state("planned")
    assert ros.got["setpoints"][-1].points


def test_rejected_route_clears_the_latched_plan(ros):
    """Plan A, then B is rejected: a late joiner sees no setpoints, B's header and ERROR."""
    ros.route(line())
    ros.wait_state("planned")
    b = ros.route(RouteInput(np.array([0.0, 500.0, 0.0]), np.array([0.0, 0.0, 1.0]), "b"))
    ros.spin_until(lambda: ros.states()[-1] == "rejected", what="B rejected")
    late = {"setpoints": [], "profile": [], "status": []}
    node = rclpy.create_node("late", context=ros.ctx)
    ros.ex.add_node(node)
    node.create_subscription(JointTrajectory, "setpoints", late["setpoints"].append, LATCHED)
    node.create_subscription(Path, "speed_profile", late["profile"].append, LATCHED)
    node.create_subscription(DiagnosticArray, "plan_status", late["status"].append, LATCHED)
    ros.spin_until(lambda: all(late.values()), what="latched messages for a late joiner")
    assert late["setpoints"][-1].points == []
    assert late["profile"][-1].poses == [] and same_header(late["profile"][-1].header, b.header)
    assert late["status"][-1].status[0].level == DiagnosticStatus.ERROR
    assert same_header(late["status"][-1].header, b.header)
    node.destroy_node()


def test_newer_route_supersedes_and_cancels_the_solve(ros):
    first = ros.route(load_route("reference"))
    ros.wait_state("planning")
    worker = ros.planner._solver._busy
    ros.route(line(500.0))
    superseded = ros.wait_state("superseded")
    assert same_header(superseded.header, first.header)
    assert superseded.status[0].level == DiagnosticStatus.WARN
    ros.spin_until(lambda: worker.poll() is not None, 10.0, "the superseded solve killed")
    ros.wait_state("planned")
    ros.spin_for(0.3)
    assert ros.got["setpoints"][-1].points[-1].positions[0] == pytest.approx(500.0, abs=1e-6)
    assert ros.states().count("planned") == 1


def test_parameter_change_and_shutdown_cancel_the_solve(ros):
    ros.route(load_route("reference"))
    ros.wait_state("planning")
    worker = ros.planner._solver._busy
    assert ros.planner.set_parameters([Parameter("aircraft.mass", value=70000.0)])[0].successful
    ros.wait_state("planning", 2)
    ros.spin_until(lambda: worker.poll() is not None, 10.0, "the old solve killed")
    worker = ros.planner._solver._busy
    spare = ros.planner._solver._spare
    ros.ex.remove_node(ros.planner)
    ros.planner.destroy_node()
    ros.planner = None
    end = time.monotonic() + 10
    while worker.poll() is None or spare.poll() is None:
        assert time.monotonic() < end, "solve processes still alive after destroy_node"
        time.sleep(0.05)


def quiet(env, seconds=1.5) -> None:
    """Nothing at all is published on the planner's topics for `seconds` (more than the
    /diagnostics period)."""
    before = {k: len(v) for k, v in env.got.items()}
    env.spin_for(seconds)
    assert {k: len(v) for k, v in env.got.items()} == before


def serving(planner, active: bool) -> None:
    """The lifecycle publishers enabled and the timers running exactly while active."""
    pubs = planner._out.publishers
    assert pubs and all(isinstance(p, LifecyclePublisher) for p in pubs.values())
    assert all(p.is_activated == active for p in pubs.values())
    assert planner._periodic and all(t.is_canceled() != active for t in planner._periodic)
    assert (planner._sub is not None) == active


def test_lifecycle_configure_activate_deactivate():
    env = Ros([Parameter("autostart", value=False), Parameter("planner.ds_curve", value=50.0)])
    try:
        planner = env.planner
        assert planner._state_machine.current_state[0] == State.PRIMARY_STATE_UNCONFIGURED
        assert planner.trigger_configure() == TransitionCallbackReturn.FAILURE  # ds_curve > ds
        assert planner.set_parameters([Parameter("planner.ds_curve", value=2.0)])[0].successful
        assert planner.trigger_configure() == TransitionCallbackReturn.SUCCESS
        serving(planner, active=False)
        env.route(line())
        quiet(env)  # inactive: not serving yet, no /diagnostics either
        assert planner.trigger_activate() == TransitionCallbackReturn.SUCCESS
        serving(planner, active=True)
        env.wait_state("planned")
        assert planner.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        serving(planner, active=False)
        env.wait_state("inactive")
        env.spin_for(0.3)
        assert env.got["setpoints"][-1].points == []
        env.route(line(400.0))
        quiet(env)  # the status is no longer repeated on /diagnostics, the route not planned
        assert env.states()[-1] == "inactive"
        assert planner.trigger_activate() == TransitionCallbackReturn.SUCCESS
        env.wait_state("planned", 2)
        env.spin_for(0.3)
        assert env.got["setpoints"][-1].points[-1].positions[0] == pytest.approx(400.0)
        workers = [planner._solver._busy, planner._solver._spare]
        assert planner.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert planner.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert planner._out is None and planner._periodic == [] and planner._solver is None
        assert all(w.wait(10) is not None for w in workers if w is not None)
        assert planner.trigger_configure() == TransitionCallbackReturn.SUCCESS  # once more
        serving(planner, active=False)
        assert planner.trigger_shutdown() == TransitionCallbackReturn.SUCCESS
        assert planner._out is None and planner._solver is None
    finally:
        env.close()


@pytest.mark.parametrize("durability,served", [("volatile", True), ("transient_local", False)])
def test_volatile_route_publisher(durability, served):
    """A default-QoS (volatile) publisher: with route_durability:=volatile it is served; with
    the default it is reported as incompatible on /diagnostics."""
    env = Ros([Parameter("route_durability", value=durability)])
    try:
        pub = env.probe.create_publisher(Path, "route", VOLATILE)
        if served:
            env.spin_until(lambda: pub.get_subscription_count() > 0, 30, "a match")
            pub.publish(route_to_path(line(), "map", env.probe.get_clock().now().to_msg()))
            env.wait_state("planned")
        else:
            env.spin_until(lambda: any("incompatible QoS" in m.status[0].message
                                       for m in env.got["diagnostics"]), 30,
                           "an incompatible-QoS report")
    finally:
        env.close()


def _with_stamps(msg: Path, stamps: dict[int, tuple[int, int]]) -> Path:
    """The route message with the given poses' stamps (sec, nanosec) set."""
    for k, (sec, nanosec) in stamps.items():
        msg.poses[k].header = Header(frame_id=msg.header.frame_id,
                                     stamp=Time(sec=sec, nanosec=nanosec))
    return msg


@pytest.mark.parametrize("case, needle", [
    ("past deadline", "deadline 10.0 s in the past"),
    ("negative dwell", "dwell -5.000 s is negative"),
    ("start beyond the route", "outside the route"),
    ("start speed above the limit", "exceeds the speed limit"),
])
def test_online_bad_inputs_are_errors_and_the_node_serves(ros, case, needle):
    """Issue 10's bad inputs: one ERROR line on plan_status naming the problem; the node
    then plans the next good route."""
    if case.startswith("start"):
        ros.planner.set_parameters([Parameter("start_s", value=1e5 if "beyond" in case
                                              else 398.0)]
                                   + ([Parameter("planner.start_speed", value=12.0)]
                                      if "speed" in case else []))
        ros.route(KM)
    else:
        msg = route_to_path(KM, "map", ros.probe.get_clock().now().to_msg())
        sec = msg.header.stamp.sec
        if case == "past deadline":
            msg = _with_stamps(msg, {3: (sec - 10, msg.header.stamp.nanosec)})
        else:  # pose 2 repeats pose 1, stamped 5 s before it
            msg.poses.insert(2, _with_stamps(route_to_path(KM, "map", msg.header.stamp),
                                             {1: (sec + 20, 0)}).poses[1])
            msg = _with_stamps(msg, {1: (sec + 25, 0)})
        ros.pub.publish(msg)
    ros.spin_until(lambda: ros.got["status"] and ros.got["status"][-1].status[0].level
                   == DiagnosticStatus.ERROR, what="ERROR status")
    text = ros.got["status"][-1].status[0].message
    assert needle in text and "\n" not in text
    ros.planner.set_parameters([Parameter("start_s", value=0.0),
                                Parameter("planner.start_speed", value=0.1)])
    ros.route(line())
    ros.wait_state("planned")
    assert ros.got["setpoints"][-1].points


def test_a_replan_is_stamped_at_the_odometrys_time(ros):
    """The replanned setpoints start at the state they were planned from: stamped with the
    odometry's stamp, not with the time they are published, which is later by the solve.
    The odometry is stamped 0.4 s before it is sent, 60 m along the route where the plan is
    still near its start, so the replan's reason is the position."""
    ros.route(KM)
    first = ros.wait_state("planned")
    start = values(first)["setpoints_stamp"]
    ros.spin_for(1.5)
    odom_pub = ros.probe.create_publisher(Odometry, "odom", VOLATILE)
    ros.spin_until(lambda: odom_pub.get_subscription_count() > 0, 30, "the odom subscription")
    stamp_ns = ros.probe.get_clock().now().nanoseconds - 400_000_000
    odom = Odometry()
    odom.header = Header(frame_id="map", stamp=Time(sec=stamp_ns // 10**9,
                                                    nanosec=stamp_ns % 10**9))
    odom.pose.pose.position.x = 60.0
    odom.twist.twist.linear.x = 4.0
    end = time.monotonic() + 60
    while "replanned" not in ros.states() and time.monotonic() < end:
        odom_pub.publish(odom)
        ros.spin_for(0.2)
    replanned = ros.wait_state("replanned", timeout=60)
    assert "position" in replanned.status[0].message
    heard_ns = ros.probe.get_clock().now().nanoseconds
    traj = ros.got["setpoints"][-1]
    assert to_nanoseconds(traj.header.stamp) == stamp_ns
    assert values(replanned)["setpoints_stamp"] == (
        f"{stamp_ns // 10**9}.{stamp_ns % 10**9:09d}") != start
    assert heard_ns - stamp_ns > 400_000_000  # publication came later than the stamp


@pytest.mark.parametrize("value, kept", [(60.0, True), (-20.0, True), (float("nan"), False),
                                         (float("inf"), False), (1e4, False), (-300.0, False)])
def test_only_real_motor_temperatures_seed_a_replan(value, kept):
    """A measured temperature the motor model cannot start from (NaN, inf, outside
    motor.initial_temperature's range) is ignored, not handed to a replan that would refuse
    it and stop the node."""
    assert valid_motor_temperature(value) is kept
