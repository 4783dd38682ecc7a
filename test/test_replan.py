"""taxi_planner.plan.replan (when and from where the node replans) and the route Path's deadlines
and stops (ros.convert.path_to_route), without DDS."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from taxi_planner.errors import InputError
from taxi_planner.params import Params
from taxi_planner.plan import plan_route
from taxi_planner.plan.replan import (
    END_MARGIN,
    Tolerances,
    along_track,
    last_deadline,
    planned_s,
    planned_speed,
    planned_time,
    replan_params,
    replan_reason,
    replans_here,
    start_state,
)
from taxi_planner.ros.convert import path_to_route
from taxi_planner.route.load import RouteInput
from taxi_planner.route.schedule import StartState

X = np.array([0.0, 400.0, 400.0, 700.0])
Y = np.array([0.0, 0.0, 300.0, 300.0])


@pytest.fixture(scope="module")
def plan():
    return plan_route(RouteInput(X, Y, "corners"), Params())


@pytest.fixture(scope="module")
def stop_plan():
    return plan_route(RouteInput(X, Y, "corners", dwell=np.array([0.0, 30.0, 0.0, 0.0])),
                      Params())


def test_along_track_projects_onto_the_grid(plan):
    g = plan.grid
    k = np.arange(0, g.n_points, 7)
    assert [along_track(plan, x, y) for x, y in zip(g.x[k], g.y[k])] == pytest.approx(
        g.s[k], abs=1e-9)
    # 3 m to the left of a straight's node: the same s
    j = int(np.searchsorted(g.s, 150.0))
    side = (g.x[j] - 3 * np.sin(g.heading[j]), g.y[j] + 3 * np.cos(g.heading[j]))
    assert along_track(plan, *side) == pytest.approx(g.s[j], abs=1e-6)
    # between two nodes of the first straight, and 2 m off it: projected, not the nearest node
    j = int(np.searchsorted(g.s, 100.0))
    mid = 0.5 * (g.s[j] + g.s[j + 1])
    assert g.s[j + 1] - g.s[j] > 1.0  # m: the nearest node would be 0.5 m or more off
    assert along_track(plan, mid, 2.0) == pytest.approx(mid, abs=1e-6)


def test_planned_s_time_and_speed_agree_with_the_plan(plan):
    g = plan.grid
    k = np.arange(1, g.n_points - 1, 5)
    assert [planned_s(plan, t) for t in plan.t[k]] == pytest.approx(g.s[k], abs=1e-6)
    assert [planned_time(plan, s) for s in g.s[k]] == pytest.approx(plan.t[k], abs=1e-6)
    assert [planned_speed(plan, t) for t in plan.t[k]] == pytest.approx(plan.v[k], abs=1e-6)
    # between nodes: constant acceleration, s and t inverse to each other
    t_mid = 0.5 * (plan.t[k] + plan.t[k + 1])
    s_mid = np.array([planned_s(plan, t) for t in t_mid])
    assert np.all((s_mid > g.s[k]) & (s_mid < g.s[k + 1]))
    assert [planned_time(plan, s) for s in s_mid] == pytest.approx(t_mid, abs=1e-6)
    assert planned_s(plan, -1.0) == g.s[0] and planned_s(plan, 1e6) == g.s[-1]


def test_a_stop_holds_the_plan_still_for_its_dwell(stop_plan):
    (k,) = stop_plan.grid.stops
    t_in, t_out = stop_plan.t[k], stop_plan.departures()[k]
    assert t_out - t_in == pytest.approx(30.0)
    for t in np.linspace(t_in, t_out, 5):
        assert planned_s(stop_plan, t) == pytest.approx(stop_plan.grid.s[k], abs=1e-9)
        assert planned_speed(stop_plan, t) == pytest.approx(0.0, abs=1e-9)
    assert planned_s(stop_plan, t_out + 5.0) > stop_plan.grid.s[k] + 1.0


def test_replan_reasons(plan):
    tol = Tolerances(time_s=2.0, distance_m=5.0)
    t = float(plan.t[plan.grid.n_points // 2])
    s = planned_s(plan, t)
    assert replan_reason(plan, t, s, tol) is None
    assert replan_reason(plan, t, s - 4.0, tol) is None
    assert "6.0 m behind" in replan_reason(plan, t, s - 6.0, tol)
    assert "6.0 m ahead of" in replan_reason(plan, t, s + 6.0, tol)
    end = float(plan.t[-1])
    assert replan_reason(plan, t, s, tol, deadline=end) is None
    # 4 m behind (within the distance), which at this speed is about 0.4 s late: a deadline
    # 1.5 s before the plan's arrival is missed by about 1.9 s (not yet), 3 s by 3.4 s
    lag = t - planned_time(plan, s - 4.0)
    assert 0.2 < lag < 2.0
    assert replan_reason(plan, t, s - 4.0, tol, deadline=end + lag - 1.9) is None
    assert "late" in replan_reason(plan, t, s - 4.0, tol, deadline=end + lag - 2.1)
    assert "early" in replan_reason(plan, t, s, tol, deadline=end + 2.1)


def test_start_state_continues_the_plan_while_tracking(plan):
    k = plan.grid.n_points // 3
    t = float(plan.t[k]) + 1e-6
    v = planned_speed(plan, t)
    assert v > 2.0
    start, source = start_state(plan, t, 123.0, v + 0.4)  # tracking: the plan's state
    assert source == "plan" and start.s == 123.0
    assert start.speed == pytest.approx(v) and start.acceleration == pytest.approx(plan.a[k])
    start, source = start_state(plan, t, 123.0, v + 0.6)  # off the plan: measured
    assert source == "measured" and start.speed == v + 0.6
    assert start.acceleration == pytest.approx(plan.a[k])
    start, source = start_state(plan, t, 123.0, 0.1)  # held: from (near) rest, free
    assert source == "measured" and start.speed == 0.1 and start.acceleration is None


HEAD = Time(sec=100)  # the route's header stamp


def _path(points, stamps) -> Path:
    msg = Path()
    msg.header.frame_id, msg.header.stamp = "map", HEAD
    for (x, y), stamp in zip(points, stamps):
        pose = PoseStamped()
        pose.header.frame_id, pose.header.stamp = "map", stamp
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        msg.poses.append(pose)
    return msg


def test_path_stamps_are_deadlines_and_repeated_poses_stops():
    points = [(0, 0), (400, 0), (400, 0), (400, 300), (700, 300)]
    stamps = [HEAD, Time(sec=200), Time(sec=230, nanosec=500_000_000), Time(), Time(sec=700)]
    route, deadline = path_to_route(_path(points, stamps), "map")
    assert route.x.tolist() == [0, 400, 400, 700] and route.y.tolist() == [0, 0, 300, 300]
    assert route.dwell.tolist() == [0.0, 30.5, 0.0, 0.0]
    # the header's own stamp on a pose is no deadline, nor are a stop's stamps
    assert deadline.tolist() == [0, 0, 0, 700_000_000_000]
    # a run of three poses at one place: one stop, the dwells add up (10 s + 20.5 s)
    points.insert(2, (400, 0))
    stamps[2:2] = [Time(sec=210)]
    route, deadline = path_to_route(_path(points, stamps), "map")
    assert route.x.tolist() == [0, 400, 400, 700]
    assert route.dwell.tolist() == [0.0, 30.5, 0.0, 0.0]
    assert deadline.tolist() == [0, 0, 0, 700_000_000_000]


def test_path_without_stamps_has_no_deadlines_or_stops():
    route, deadline = path_to_route(_path([(0, 0), (10, 0), (10, 0), (20, 0)], [HEAD] * 4),
                                    "map")
    assert route.dwell is None and route.x.tolist() == [0, 10, 20]
    assert not deadline.any()


def test_negative_dwell_is_refused_with_its_pose():
    stamps = [Time(), Time(sec=50), Time(sec=40), Time()]
    with pytest.raises(InputError, match=r"pose 2: dwell -10.000 s is negative"):
        path_to_route(_path([(0, 0), (10, 0), (10, 0), (20, 0)], stamps), "map")


def test_no_replan_while_standing_where_the_plan_starts_from_rest():
    """A held aircraft at the start of a replan from rest: the plan waits for it."""
    from taxi_planner.route.schedule import StartState

    route = RouteInput(X, Y, "corners")
    rest = plan_route(route, Params(), start=StartState(s=200.0, speed=0.0))
    tol = Tolerances()
    assert replan_reason(rest, 30.0, 200.0, tol, speed=0.0) is None
    assert "behind" in replan_reason(rest, 30.0, 200.0, tol)  # without the speed: judged
    assert "behind" in replan_reason(rest, 30.0, 200.0, tol, speed=0.2)  # it moves


def test_where_a_replan_continues_the_plan(plan):
    """Not within END_MARGIN of the end, and not still standing at a first plan's start
    (there a plan from the start serves); a replanned plan (its own start) replans there."""
    end = float(plan.grid.s[-1])
    assert replans_here(plan, 300.0, 5.0)
    assert not replans_here(plan, end - END_MARGIN / 2, 1.0)
    assert not replans_here(plan, 0.2, 0.05)
    assert replans_here(plan, 0.2, 0.5)  # already moving
    rest = dataclasses.replace(plan, start=StartState(s=0.0, speed=0.0))
    assert replans_here(rest, 0.2, 0.05)


def test_last_deadline_and_replan_params():
    assert last_deadline(None) is None
    assert last_deadline(np.array([np.nan, np.nan])) is None
    assert last_deadline(np.array([10.0, np.nan, 42.0, np.nan])) == 42.0
    base = Params()
    hot = replan_params(base, {"left": 80.0, "right": 95.0}, deadline_lost=False)
    assert hot.motor.initial_temperature == 95.0 and hot.planner.epsilon == base.planner.epsilon
    lost = replan_params(base, {}, deadline_lost=True)
    assert lost.planner.epsilon == 1.0 and lost.motor == base.motor
