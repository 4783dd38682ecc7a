"""Conversions between core objects and ROS messages (no rclpy node code)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import ColorRGBA, Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from ..errors import InputError
from ..params import check_value
from ..route.load import RouteInput

if TYPE_CHECKING:  # imported where used: the route publisher needs neither the planner nor
    from ..plan import Plan  # the simulator, and the mock only the latter
    from ..sim.tracking import Reference

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
VOLATILE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
JOINTS = ("path", "left_main_gear_motor", "right_main_gear_motor", "nose_gear")
STATUS_NAME = "taxi_planner: plan"
CORNER_CURVATURE = 1e-3  # 1/m: grid points curving more than this belong to a corner marker


def path_to_route(msg: Path, frame_id: str) -> tuple[RouteInput, np.ndarray]:
    """Route vertices from a nav_msgs/Path, and the deadline of each vertex (ROS time in ns,
    0 = none). InputError for a wrong frame, no poses or a negative dwell.

    A pose stamp that is neither zero nor the Path header's stamp (the usual copy of the
    header) is a deadline at that pose. Two consecutive poses at the same position are a
    hold-short stop: one vertex, whose dwell is the difference of their stamps (s); their
    stamps are not deadlines.
    """
    if msg.header.frame_id != frame_id:
        raise InputError(f"route: frame_id '{msg.header.frame_id}' is not the configured "
                         f"'{frame_id}'")
    if not msg.poses:
        raise InputError("route: the Path has no poses")
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses], dtype=float)
    stamp = np.array([to_nanoseconds(p.header.stamp) for p in msg.poses], dtype=np.int64)
    header = to_nanoseconds(msg.header.stamp)
    repeat = np.flatnonzero(np.all(xy[1:] == xy[:-1], axis=1)) + 1  # pose i repeats i - 1
    dwell = np.zeros(len(msg.poses))
    dwell[repeat - 1] = (stamp[repeat] - stamp[repeat - 1]) / 1e9
    if np.any(dwell < 0):
        k = int(np.flatnonzero(dwell < 0)[0])
        raise InputError(f"route: pose {k + 1}: dwell {dwell[k]:.3f} s is negative (its stamp "
                         f"is before pose {k}'s at the same position)")
    deadline = np.where((stamp != 0) & (stamp != header), stamp, 0)
    deadline[repeat] = 0
    deadline[repeat - 1] = 0
    keep = np.setdiff1d(np.arange(len(msg.poses)), repeat)
    if keep.size < 2:  # one position only: the core says why that is no route
        return RouteInput(xy[:, 0], xy[:, 1], "route"), np.zeros(len(msg.poses), np.int64)
    dwell = np.add.reduceat(dwell, keep)  # a run of repeats adds up into its first pose
    has_stop = bool(np.any(dwell > 0))
    route = RouteInput(xy[keep, 0], xy[keep, 1], "route",
                       dwell=dwell if has_stop else None)
    return route, deadline[keep]


def route_to_path(route: RouteInput, frame_id: str, stamp) -> Path:
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    for x, y in zip(route.x, route.y):
        pose = PoseStamped()
        pose.header = Header(frame_id=frame_id, stamp=stamp)  # its own: not the Path's object
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def to_nanoseconds(t) -> int:
    """A builtin_interfaces Time or Duration as integer nanoseconds."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def duration(t: float) -> Duration:
    """Seconds as a Duration, rounded to the nanosecond with the carry into sec."""
    sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def add_seconds(stamp: Time, t: float) -> Time:
    sec, nanosec = divmod(to_nanoseconds(stamp) + int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_text(stamp: Time) -> str:
    return f"{stamp.sec}.{stamp.nanosec:09d}"


def plan_to_setpoints(plan: Plan, period: float, frame_id: str, stamp) -> JointTrajectory:
    """JointTrajectory at a fixed period, stamped `stamp` (publication; docs/ros.md)."""
    from ..plan import setpoint_arrays

    arr = setpoint_arrays(plan, period)
    msg = JointTrajectory(header=Header(frame_id=frame_id, stamp=stamp),
                          joint_names=list(JOINTS))
    for k in range(arr["t"].size):
        msg.points.append(JointTrajectoryPoint(
            positions=arr["positions"][k].tolist(), velocities=arr["velocities"][k].tolist(),
            accelerations=arr["accelerations"][k].tolist(), effort=arr["effort"][k].tolist(),
            time_from_start=duration(float(arr["t"][k]))))
    return msg


def empty_setpoints(frame_id: str, stamp) -> JointTrajectory:
    """No points: replaces a latched plan that no longer belongs to the current route."""
    return JointTrajectory(header=Header(frame_id=frame_id, stamp=stamp),
                           joint_names=list(JOINTS))


def plan_to_speed_profile(plan: Plan | None, route_header: Header, start_stamp) -> Path:
    """The route's header; each grid pose stamped start + its planned arrival time, with
    x, y and heading (as orientation) of the planned path. No poses for no plan."""
    msg = Path(header=route_header)
    if plan is None:
        return msg
    g = plan.grid
    for x, y, psi, t in zip(g.x, g.y, g.heading, plan.t):
        pose = PoseStamped()
        pose.header.frame_id = route_header.frame_id
        pose.header.stamp = add_seconds(start_stamp, float(t))
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.z = math.sin(psi / 2)
        pose.pose.orientation.w = math.cos(psi / 2)
        msg.poses.append(pose)
    return msg


def pose_heading(pose) -> float:
    q = pose.orientation
    return 2.0 * math.atan2(q.z, q.w)


def plan_values(plan: Plan) -> dict:
    s = plan.summary
    return {
        "travel_time_s": s["travel_time_s"], "fuel_kg": s["fuel_kg"],
        "fuel_idle_kg": s["fuel_idle_kg"], "fuel_drive_kg": s["fuel_drive_kg"],
        "heat_left": s["heat_left"], "heat_right": s["heat_right"],
        "max_motor_power_w": s["max_motor_power_w"],
        "solve_time_ms": s["solve_time_s"] * 1e3, "n_points": s["n_points"],
        "epsilon": plan.epsilon,
        "heat_limit": "null" if plan.heat_limit is None else plan.heat_limit,
    }


def plan_status(route_header: Header, state: str, level: int, message: str,
                values: dict | None = None) -> DiagnosticArray:
    """The route's header, and one status: `state` (planning, planned, superseded, rejected,
    infeasible, inactive) and the route's stamp beside the given values."""
    st = DiagnosticStatus(name=STATUS_NAME, hardware_id="taxi_planner", level=level,
                          message=message)
    values = {"state": state, "route_stamp": stamp_text(route_header.stamp),
              "route_frame_id": route_header.frame_id, **(values or {})}
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return DiagnosticArray(status=[st], header=route_header)


def corner_spans(curvature: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) grid index of each run of points curving more than CORNER_CURVATURE."""
    curved = np.abs(curvature) > CORNER_CURVATURE
    edges = np.flatnonzero(np.diff(np.concatenate([[0], curved.astype(int), [0]])))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _speed_colour(v: float, v_max: float) -> ColorRGBA:
    share = min(max(v / v_max, 0.0), 1.0) if v_max > 0 else 0.0
    return ColorRGBA(r=1.0 - share, g=share, b=0.2, a=1.0)  # red slow, green fast


def plan_markers(plan: Plan | None, header: Header) -> MarkerArray:
    """The planned path coloured by speed (red 0 to green at the top speed) and one marker
    with a label per corner: smallest radius and its speed limit. DELETEALL first."""
    out = MarkerArray(markers=[Marker(header=header, ns="taxi_planner",
                                      action=Marker.DELETEALL)])
    if plan is None:
        return out
    g = plan.grid
    line = Marker(header=header, ns="taxi_planner/path", id=0, type=Marker.LINE_STRIP,
                  action=Marker.ADD)
    line.pose.orientation.w = 1.0
    line.scale.x = 1.0
    v_max = float(plan.v.max())
    line.points = [Point(x=float(x), y=float(y)) for x, y in zip(g.x, g.y)]
    line.colors = [_speed_colour(float(v), v_max) for v in plan.v]
    out.markers.append(line)
    for k, (a, b) in enumerate(corner_spans(g.curvature)):
        i = a + int(np.argmax(np.abs(g.curvature[a:b + 1])))
        text = (f"R {1 / abs(g.curvature[i]):.0f} m, limit {g.speed_limit[a:b + 1].min():.1f} "
                f"m/s, plan {plan.v[a:b + 1].max():.1f} m/s")
        for mid, kind in ((2 * k + 1, Marker.SPHERE), (2 * k + 2, Marker.TEXT_VIEW_FACING)):
            m = Marker(header=header, ns="taxi_planner/corners", id=mid, type=kind,
                       action=Marker.ADD, text=text if kind == Marker.TEXT_VIEW_FACING else "")
            m.pose.position.x, m.pose.position.y = float(g.x[i]), float(g.y[i])
            m.pose.position.z = 0.0 if kind == Marker.SPHERE else 5.0
            m.pose.orientation.w = 1.0
            m.scale.x = m.scale.y = m.scale.z = 3.0
            m.color = ColorRGBA(r=1.0, g=0.6, b=0.0, a=0.8)
            out.markers.append(m)
    return out


def setpoints_to_reference(msg: JointTrajectory) -> Reference:
    """The tracking reference from a setpoints message (joint layout as published)."""
    from ..sim.tracking import Reference

    if list(msg.joint_names) != list(JOINTS) or len(msg.points) < 2:
        raise InputError("setpoints: expected the taxi_planner joint layout and >= 2 points")
    t = np.array([to_nanoseconds(p.time_from_start) * 1e-9 for p in msg.points])
    pos = np.array([p.positions for p in msg.points])
    vel = np.array([p.velocities for p in msg.points])
    eff = np.array([p.effort for p in msg.points])
    return Reference(t=t, s=pos[:, 0], v=vel[:, 0], torque_l=eff[:, 1], torque_r=eff[:, 2],
                     steering=pos[:, 3])


def deadlines_after(due_ns: np.ndarray, start_ns: int, drop_past: bool) -> np.ndarray | None:
    """Per vertex: the deadlines due_ns (ROS time in ns, 0 = none) in s after start_ns (nan =
    none); None without any. drop_past: a deadline already past is dropped (a replan)
    instead of kept, negative, for the caller to reject."""
    if not np.any(due_ns):
        return None
    rel = np.where(due_ns != 0, (due_ns - start_ns) / 1e9, np.nan)
    if drop_past:
        rel[rel <= 0] = np.nan
    return rel


def valid_motor_temperature(value: float) -> bool:
    """A measured motor temperature (degC) that a replan can start from: one that
    motor.initial_temperature accepts (finite, within its range); others are ignored."""
    try:
        check_value("motor", "initial_temperature", float(value))
    except InputError:
        return False
    return True
