"""The planner node's messages carry the plan's values, over real DDS: torques per side and
per setpoint, the status values, parameter values that reach the plan, and a newer route that
really supersedes one being solved.

The node solves in its child process; the expected values come from the core (plan_route,
resample) on the same route with the node's own parameters, in this process.
"""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="ROS 2 wheels (the [ros] extra) not installed")

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from test_planner_node import Ros, line, times, values  # noqa: E402

from taxi_planner.params import SECTIONS, Params  # noqa: E402
from taxi_planner.plan import plan_route, resample  # noqa: E402
from taxi_planner.ros.convert import stamp_text  # noqa: E402
from taxi_planner.ros.planner_node import NODE_DEFAULTS  # noqa: E402
from taxi_planner.route.load import RouteInput  # noqa: E402

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# a 90 degree polyline corner: the default (sideslip) plan steers with differential torque
CORNER = RouteInput(np.array([0.0, 250.0, 250.0]), np.array([0.0, 0.0, 250.0]), "corner")
STATUS_KEYS = ("travel_time_s", "fuel_kg", "fuel_idle_kg", "fuel_drive_kg", "heat_left",
               "heat_right", "max_motor_power_w")


@pytest.fixture()
def ros():
    env = Ros(domain_slot=2)
    yield env
    env.close()


def planned(ros, route_msg, count=1):
    """The `count`-th planned status, which must belong to `route_msg`."""
    status = ros.wait_state("planned", count)
    assert values(status)["route_stamp"] == stamp_text(route_msg.header.stamp), \
        "the plan published is another route's"
    ros.spin_for(0.3)  # the setpoints were published just before the status
    return status


def test_setpoints_and_status_carry_the_plans_values(ros):
    msg = ros.route(CORNER)
    status = planned(ros, msg)
    plan = plan_route(CORNER, ros.planner.params())  # the node's parameters, the same route
    ref = resample(plan, ros.planner.get_parameter("output_period").value)
    traj = ros.got["setpoints"][-1]
    effort = np.array([p.effort for p in traj.points])
    np.testing.assert_allclose(times(traj), ref["t"], atol=1e-6)  # every setpoint point
    np.testing.assert_allclose([p.positions[0] for p in traj.points], ref["s"], atol=1e-6)
    np.testing.assert_allclose([p.velocities[0] for p in traj.points], ref["v"], atol=1e-4)
    # per setpoint and per side: joint 1 is the left motor, joint 2 the right
    np.testing.assert_allclose(effort[:, 1], ref["torque_left"], rtol=1e-6, atol=1e-2)
    np.testing.assert_allclose(effort[:, 2], ref["torque_right"], rtol=1e-6, atol=1e-2)
    np.testing.assert_allclose(effort[:, 3], ref["nose_gear_force"], rtol=1e-6, atol=1e-2)
    assert np.abs(ref["torque_right"] - ref["torque_left"]).max() > 500.0  # the sides differ
    kv = values(status)
    assert status.status[0].level == DiagnosticStatus.OK
    assert status.header.frame_id == msg.header.frame_id == kv["route_frame_id"] == "map"
    assert stamp_text(status.header.stamp) == stamp_text(msg.header.stamp)
    assert kv["setpoints_stamp"] == stamp_text(traj.header.stamp)  # the plan's t = 0
    # ms: the node's latency (route received to plan published) contains the solve
    assert 0.0 < float(kv["solve_time_ms"]) < float(kv["latency_ms"]) < 120e3
    for key in STATUS_KEYS:
        assert float(kv[key]) == pytest.approx(plan.summary[key], rel=1e-6), key
    assert int(kv["n_points"]) == plan.grid.n_points
    assert float(kv["epsilon"]) == plan.epsilon and kv["heat_limit"] == "null"
    assert float(kv["fuel_idle_kg"]) + float(kv["fuel_drive_kg"]) == pytest.approx(
        float(kv["fuel_kg"]), rel=1e-9)
    assert float(kv["travel_time_s"]) == pytest.approx(times(traj)[-1], abs=1e-6)


def test_parameter_values_reach_the_plan(ros):
    planner, defaults = ros.planner, Params()
    for section, cls in SECTIONS.items():  # every core parameter, declared with its value
        for key in cls.__dataclass_fields__:
            name = f"{section}.{key}"
            value = NODE_DEFAULTS.get(name, getattr(getattr(defaults, section), key))
            assert planner.get_parameter(name).value == ("null" if value is None else value), name
    torque = 0.5 * defaults.motor.torque_max
    changes = [Parameter("motor.torque_max", value=torque),
               Parameter("planner.epsilon", value=1.0)]
    assert all(r.successful for r in planner.set_parameters(changes))
    expected = defaults.replace("motor", torque_max=torque).replace(
        "planner", epsilon=1.0, end_speed=NODE_DEFAULTS["planner.end_speed"])
    assert planner.params() == expected
    route = line(600.0)
    kv = values(planned(ros, ros.route(route)))
    effort = np.array([p.effort for p in ros.got["setpoints"][-1].points])
    peak = np.abs(effort[:, 1:3]).max()
    assert torque * 0.99 < peak <= torque * (1 + 1e-5)  # the lower bound holds and binds
    plan = plan_route(route, expected)
    assert float(kv["epsilon"]) == 1.0
    assert float(kv["travel_time_s"]) == pytest.approx(plan.summary["travel_time_s"], rel=1e-6)
    # the same route with the default bound is faster: the parameter made the difference
    faster = plan_route(route, defaults.replace("planner", epsilon=1.0, end_speed=0.0))
    assert float(kv["travel_time_s"]) > faster.summary["travel_time_s"] * 1.02


def test_superseded_routes_are_dropped_under_a_real_race(ros):
    """Routes A and B are each held in their solve (the solve process stopped before it gets
    the job) until the next route has arrived; only C's plan may ever be published, and the
    held solves must be killed."""
    solver, held = ros.planner._solver, []

    def hold_next_solve():
        proc = solver._spare  # the process the next route's solve is given to
        os.kill(proc.pid, signal.SIGSTOP)
        held.append(proc)

    try:
        hold_next_solve()
        a = ros.route(line(700.0))
        ros.wait_state("planning")
        assert solver._busy is held[0]
        hold_next_solve()
        b = ros.route(line(500.0))
        ros.wait_state("superseded")
        c = ros.route(line(400.0))
        ros.wait_state("superseded", 2)
    finally:
        for proc in held:  # a solve that was not killed runs on and would publish
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGCONT)
    planned(ros, c)
    ros.spin_for(2.0)  # time for a held solve to finish, had it been let go on
    for proc in held:
        ros.spin_until(lambda p=proc: p.poll() is not None, 10.0, "the held solve killed")
        assert proc.returncode == -signal.SIGKILL
    superseded = [m for m in ros.got["status"] if values(m)["state"] == "superseded"]
    assert [values(m)["route_stamp"] for m in superseded] == [
        stamp_text(a.header.stamp), stamp_text(b.header.stamp)]
    oks = [m for m in ros.got["status"] if values(m)["state"] == "planned"]
    assert [values(m)["route_stamp"] for m in oks] == [stamp_text(c.header.stamp)]
    ends = [m.points[-1].positions[0] for m in ros.got["setpoints"] if m.points]
    assert ends == pytest.approx([400.0], abs=1e-6)
