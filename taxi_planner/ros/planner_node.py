"""`planner` lifecycle node (name taxi_planner): route in, setpoints, speed profile and status out.

Every core parameter is a ROS parameter (`aircraft.mass`, ...), plus `output_period`,
`frame_id`, `route_durability`, `autostart` and the replanning ones (`replan_period`,
`replan_time_tolerance`, `replan_distance_tolerance`). configure checks the parameters and
creates the lifecycle publishers and timers and starts the solve process; activate enables
the publishers (the base class), starts the timers and subscribes to `route`, `odom` and the
motor temperatures; deactivate clears the latched plan, says `inactive`, unsubscribes, stops
the timers and disables the publishers; cleanup and shutdown destroy them and stop the solve
process. Inactive, the node publishes nothing. Each solve runs in a child process
(solve_worker) that a newer route, a parameter change or shutdown kills, so only the newest
route's plan is ever published.

Replanning (issue 10, taxi_planner.plan.replan): every replan_period the latest odometry is
measured against the served plan; when it is off by more than the tolerances, the rest of
the route is planned from the measured state (warm-started from the served plan), and
published stamped with the odometry's time. A parameter change, or a new route message with
the same vertices (new deadlines), while the aircraft drives, replans the same way.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.timer import Timer
from sensor_msgs.msg import Temperature
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..errors import InputError
from ..params import NODE_NAME, SECTIONS, Params
from ..plan import Plan  # with cvxpy: imported before the node spins, so no callback waits on it
from ..plan.replan import (
    Tolerances,
    along_track,
    planned_speed,
    replan_reason,
    start_state,
)
from ..route.schedule import StartState
from .convert import (
    LATCHED,
    STATUS_NAME,
    VOLATILE,
    empty_setpoints,
    path_to_route,
    plan_markers,
    plan_status,
    plan_to_setpoints,
    plan_to_speed_profile,
    plan_values,
    stamp_text,
    to_nanoseconds,
)
from .parameters import check_params, declare_core_parameters, read_params, validate_changes
from .runner import run_node
from .solve_worker import SolveProcess

POLL = 0.05  # s: how often the solve process is checked
DIAGNOSTICS_PERIOD = 1.0  # s: /diagnostics repeats the latest status this often
DURABILITY = {"transient_local": LATCHED, "volatile": VOLATILE}
NODE_DEFAULTS = {"planner.end_speed": 0.0}  # setpoints end at rest, as trajectory consumers expect
OUTPUT_ONLY = ("output_period",)  # changing these re-publishes the plan without a solve
REPLANNING = ("replan_period", "replan_time_tolerance", "replan_distance_tolerance")
# s: odometry stamped farther from the node's clock (stale, or a simulator on a clock of its
# own) neither triggers nor seeds a replan
ODOM_FRESH = 2.0
END_MARGIN = 2.0  # m before the route's end: no replan that close
ROUTE_INPUT = ("frame_id", "start_s")  # changing these re-reads the route
LEVEL = {"planning": DiagnosticStatus.OK, "planned": DiagnosticStatus.OK,
         "replanning": DiagnosticStatus.OK, "replanned": DiagnosticStatus.OK,
         "superseded": DiagnosticStatus.WARN, "inactive": DiagnosticStatus.WARN}


class PlannerNode(LifecycleNode):
    """The planner as a managed (lifecycle) node, named taxi_planner.

    Subscribes (while active): `route` (nav_msgs/Path; a pose's stamp is its deadline, zero
    none; durability per `route_durability`), `odom` (nav_msgs/Odometry) and
    `motor_temperature/left|right` (sensor_msgs/Temperature, degC).
    Publishes (lifecycle publishers, latched but /diagnostics): `setpoints`
    (trajectory_msgs/JointTrajectory: path position m, left and right motor torque N m, nose
    gear force N, every `output_period` s), `speed_profile` (nav_msgs/Path, the plan's poses
    stamped at their planned times), `plan_markers` (visualization_msgs/MarkerArray),
    `plan_status` (diagnostic_msgs/DiagnosticArray: state, travel time s, fuel kg, heat,
    latency ms, ...) and `/diagnostics` (the same status, repeated every
    DIAGNOSTICS_PERIOD s).
    Parameters: every core parameter (`aircraft.mass` kg, ..., `planner.end_speed` m/s,
    default 0), `output_period` s, `frame_id`, `route_durability` (read only), `autostart`
    (configure and activate at start-up, read only), `start_s` m, `replan_period` s (0:
    never), `replan_time_tolerance` s and `replan_distance_tolerance` m.
    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        declare_core_parameters(self, defaults=NODE_DEFAULTS)
        self.declare_parameter("output_period", 0.5, ParameterDescriptor(
            description="setpoint time step [s]",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=10.0)]))
        self.declare_parameter("frame_id", "map", ParameterDescriptor(
            description="frame the route must be given in (not empty)"))
        self.declare_parameter("route_durability", "transient_local", ParameterDescriptor(
            description="route subscription durability: transient_local (latched routes; "
            "volatile publishers do not match) or volatile (any publisher, no late join)",
            read_only=True))
        self.declare_parameter("autostart", True, ParameterDescriptor(
            description="configure and activate at start-up", read_only=True))
        self.declare_parameter("start_s", 0.0, ParameterDescriptor(
            description="plan each route from this arc length [m] (at planner.start_speed)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e6)]))
        self.declare_parameter("replan_period", 1.0, ParameterDescriptor(
            description="how often the odometry is checked against the plan [s]; 0 = never "
            "replan", floating_point_range=[FloatingPointRange(from_value=0.0, to_value=60.0)]))
        self.declare_parameter("replan_time_tolerance", 2.0, ParameterDescriptor(
            description="replan when the predicted arrival misses the last deadline by more "
            "[s]", floating_point_range=[FloatingPointRange(from_value=0.01, to_value=600.0)]))
        self.declare_parameter("replan_distance_tolerance", 5.0, ParameterDescriptor(
            description="replan when the aircraft is farther along-track from the plan [m]",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=1000.0)]))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._solver: SolveProcess | None = None  # from configure to cleanup
        self._sub: list | None = None  # the subscriptions, while active
        self._pubs: dict = {}  # the lifecycle publishers, from configure to cleanup
        self._periodic: list[Timer] = []  # the timers (created cancelled), from configure
        self._route: Path | None = None  # the current route message
        self._route_input = None  # its RouteInput, and the deadline per vertex (ROS ns, 0 none)
        self._deadline_ns = np.zeros(0, dtype=np.int64)
        self._start_ns = 0  # ROS time (ns) of the served plan's t = 0, its setpoints' stamp
        self._job: dict = {}  # the solve in flight: kind, reason, start_ns, served plan
        self._odom: tuple | None = None  # (stamp ns, x, y, speed), the latest odometry
        self._temperature: dict[str, float] = {}  # degC per side, the latest measured
        self._last_check = -math.inf  # s (node clock) of the last replan check
        self._replans = 0
        self._late: str | None = None  # why the route's deadlines can no longer be met
        self._clock_wait = False  # a route waits for the simulated clock to start
        self._since = 0.0  # time.monotonic() of the route or change being planned
        self._params: Params | None = None  # the parameters of the current route's plan
        self._plan: Plan | None = None
        self._status: DiagnosticArray | None = None
        self._latency_ms = 0.0
        self._configure_error = ""
        if self.get_parameter("autostart").value:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise InputError(self._configure_error)
            self.trigger_activate()

    # lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Check the parameters; create the publishers and the (cancelled) timers; start the
        solve process."""
        try:
            self._check_configuration()
        except InputError as exc:
            self._configure_error = f"{NODE_NAME}: {exc}"
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._pubs = {
            "setpoints": self.create_lifecycle_publisher(JointTrajectory, "setpoints", LATCHED),
            "profile": self.create_lifecycle_publisher(Path, "speed_profile", LATCHED),
            "status": self.create_lifecycle_publisher(DiagnosticArray, "plan_status", LATCHED),
            "markers": self.create_lifecycle_publisher(MarkerArray, "plan_markers", LATCHED),
            "diagnostics": self.create_lifecycle_publisher(DiagnosticArray, "/diagnostics",
                                                           VOLATILE),
        }
        # the solve is polled on the steady clock: with use_sim_time a simulator may hold its
        # clock while a plan is being made; the replan check runs on the node's clock
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._periodic = [
            self.create_timer(POLL, self._poll, clock=steady, autostart=False),
            self.create_timer(DIAGNOSTICS_PERIOD, self._repeat_diagnostics, clock=steady,
                              autostart=False),
            self.create_timer(POLL, self._check_replan, autostart=False)]
        self._solver = SolveProcess()
        return super().on_configure(state)

    def _check_configuration(self) -> None:
        """InputError unless the parameters make a planner."""
        check_params(self)
        if not self.get_parameter("frame_id").value:
            raise InputError("frame_id must not be empty")
        durability = self.get_parameter("route_durability").value
        if durability not in DURABILITY:
            raise InputError(f"route_durability = {durability!r} is not one of "
                             f"{', '.join(DURABILITY)}")

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Subscribe and start the timers; the base class enables the publishers."""
        qos = DURABILITY[self.get_parameter("route_durability").value]
        self._sub = [self.create_subscription(
            Path, "route", self._on_route, qos,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._incompatible)),
            self.create_subscription(Odometry, "odom", self._on_odom, VOLATILE)] + [
            self.create_subscription(Temperature, f"motor_temperature/{side}",
                                     lambda m, side=side: self._temperature.__setitem__(
                                         side, m.temperature), VOLATILE)
            for side in ("left", "right")]
        for timer in self._periodic:
            timer.reset()
        self._status = None  # /diagnostics says "waiting for a route" until one is planned
        self.get_logger().info(
            f"ready: waiting for routes (frame {self.get_parameter('frame_id').value}, "
            f"output_period {self.get_parameter('output_period').value} s)")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Clear the latched plan and say `inactive` while the publishers are still enabled;
        then the base class disables them."""
        route = self._route
        self._stop_serving()
        if route is not None:
            self._clear_outputs(route.header)
            self._publish_status(route.header, "inactive", "deactivated: no plan served")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop_serving()
        self._release()
        return super().on_shutdown(state)

    def _stop_serving(self) -> None:
        """Stop the timers, unsubscribe, cancel the solve and forget the route: the callbacks
        that serve routes cannot run again until the next activate."""
        for timer in self._periodic:
            timer.cancel()
        for sub in self._sub or ():
            self.destroy_subscription(sub)
        self._sub = None
        if self._solver is not None:
            self._solver.cancel()
        self._route, self._plan, self._params, self._job = None, None, None, {}
        self._odom, self._clock_wait = None, False

    def _close_solver(self) -> None:
        if self._solver is not None:
            self._solver.close()
            self._solver = None

    def _release(self) -> None:
        """Destroy what configure made: the solve process, the timers and the publishers."""
        self._close_solver()
        for timer in self._periodic:
            self.destroy_timer(timer)
        self._periodic = []
        for pub in self._pubs.values():
            self.destroy_lifecycle_publisher(pub)
        self._pubs = {}

    def destroy_node(self) -> None:
        self._close_solver()
        super().destroy_node()

    # parameters --------------------------------------------------------------------------
    def params(self) -> Params:
        return read_params(self)

    def _validate(self, changes) -> SetParametersResult:
        for p in changes:
            if p.name == "frame_id" and not p.value:
                return SetParametersResult(successful=False, reason="frame_id must not be empty")
        return validate_changes(self, changes)

    def _on_parameters_set(self, changes) -> None:
        if self._route is None:  # inactive (no route while inactive), or no route yet
            return
        names = {p.name for p in changes}
        core = any(n.partition(".")[0] in SECTIONS for n in names)
        if core and not names & set(ROUTE_INPUT) and self.params() != self._params \
                and self._replan_now("parameters changed"):
            return
        if names & set(ROUTE_INPUT) or (core and self.params() != self._params):
            self._since = time.monotonic()
            self._start_plan()
        elif names & set(OUTPUT_ONLY) and self._plan is not None:
            self._publish_plan(self._plan, self._latency_ms)

    # routes and plans --------------------------------------------------------------------
    def _incompatible(self, info) -> None:
        text = (f"a route publisher has incompatible QoS (policy id {info.last_policy_kind}); "
                f"publish it reliable and transient-local, or set route_durability:=volatile")
        self.get_logger().error(text)
        self._publish_diagnostics(DiagnosticArray(
            header=Header(stamp=self.get_clock().now().to_msg()),
            status=[DiagnosticStatus(name=f"{NODE_NAME}: route subscription",
                                     hardware_id=NODE_NAME, level=DiagnosticStatus.ERROR,
                                     message=text)]))

    def _on_route(self, msg: Path) -> None:
        if self._solver.busy and self._job.get("kind") == "planned":
            self._publish_status(self._route.header, "superseded",
                                 f"superseded by the route stamped {stamp_text(msg.header.stamp)}")
        if self._same_vertices(msg):  # new deadlines for the route being driven
            self._route = msg
            self._route_input, self._deadline_ns = path_to_route(
                msg, self.get_parameter("frame_id").value)
            self._late = None
            if self._replan_now("new deadlines"):
                return
        self._route, self._since = msg, time.monotonic()
        self._start_plan()

    def _same_vertices(self, msg: Path) -> bool:
        if self._route_input is None or self._plan is None:
            return False
        try:
            route, _ = path_to_route(msg, self.get_parameter("frame_id").value)
        except InputError:
            return False
        old = self._route_input
        return (np.array_equal(route.x, old.x) and np.array_equal(route.y, old.y)
                and np.array_equal(np.asarray(route.dwell), np.asarray(old.dwell)))

    def _on_odom(self, msg: Odometry) -> None:
        v = msg.twist.twist.linear
        self._odom = (to_nanoseconds(msg.header.stamp), msg.pose.pose.position.x,
                      msg.pose.pose.position.y, math.hypot(v.x, v.y))

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _arrive_by(self, start_ns: int, drop_past: bool) -> np.ndarray | None:
        """Per vertex: the deadlines in s after start_ns (nan = none); None without any.
        drop_past: a deadline already past is dropped (a replan) instead of rejected."""
        due = self._deadline_ns
        if not np.any(due):
            return None
        rel = np.where(due != 0, (due - start_ns) / 1e9, np.nan)
        if drop_past:
            rel[rel <= 0] = np.nan
        return rel

    def _start_plan(self) -> None:
        """Cancel any solve, clear the latched plan, check the route and start its solve."""
        header = self._route.header
        self._solver.cancel()
        self._plan, self._params, self._job, self._late = None, self.params(), {}, None
        self._clear_outputs(header)
        start_ns = self._now_ns()
        if start_ns == 0:  # use_sim_time and no /clock yet: plan once the clock runs
            self._clock_wait = True
            self._publish_status(header, "planning", "waiting for the clock (use_sim_time)")
            return
        self._clock_wait = False
        try:
            self._route_input, self._deadline_ns = path_to_route(
                self._route, self.get_parameter("frame_id").value)
            arrive = self._arrive_by(start_ns, drop_past=False)
            if arrive is not None and np.any(arrive <= 0):
                k = int(np.flatnonzero(arrive <= 0)[0])
                raise InputError(f"route: pose {k}: deadline {-arrive[k]:.1f} s in the past")
        except InputError as exc:
            self._publish_status(header, "rejected", str(exc), DiagnosticStatus.ERROR)
            return
        route = dataclasses.replace(self._route_input, arrive_by=arrive)
        self._job = {"kind": "planned", "start_ns": start_ns}
        start_s = self.get_parameter("start_s").value
        self._solver.start(route, self._params,
                           start=StartState(s=start_s) if start_s > 0 else None)
        self._publish_status(header, "planning", "planning")
        due = "" if arrive is None else f", last deadline in {np.nanmax(arrive):.1f} s"
        self.get_logger().info(f"planning the route stamped {stamp_text(header.stamp)} "
                               f"({len(self._route.poses)} poses{due})")

    # replanning --------------------------------------------------------------------------
    def _measured(self):
        """(t s after the served plan's start, s on the route in m, speed m/s, stamp ns) of
        the latest fresh odometry, or None."""
        if self._odom is None or self._plan is None:
            return None
        stamp, x, y, speed = self._odom
        if abs(self._now_ns() - stamp) / 1e9 > ODOM_FRESH or stamp < self._start_ns:
            return None
        return (stamp - self._start_ns) / 1e9, along_track(self._plan, x, y), speed, stamp

    def _check_replan(self) -> None:
        period = self.get_parameter("replan_period").value
        now = self._now_ns() / 1e9
        if (period <= 0 or self._plan is None or self._solver.busy
                or now - self._last_check < period):
            return
        self._last_check = now
        measured = self._measured()
        if measured is None:
            return
        t, s, speed, stamp = measured
        tol = Tolerances(self.get_parameter("replan_time_tolerance").value,
                         self.get_parameter("replan_distance_tolerance").value)
        arrive = None if self._late else self._arrive_by(self._start_ns, drop_past=True)
        last = None if arrive is None or np.all(np.isnan(arrive)) else float(
            arrive[np.flatnonzero(np.isfinite(arrive))[-1]])
        reason = replan_reason(self._plan, t, s, tol, last, speed)
        if reason is not None:
            self._replan_now(reason)

    def _replan_now(self, reason: str) -> bool:
        """Replan the rest of the route from the measured state; False if the aircraft is not
        driving the served plan (then the caller plans from the start)."""
        if self.get_parameter("replan_period").value <= 0 and reason not in (
                "parameters changed", "new deadlines"):
            return False
        measured = self._measured()
        if measured is None:
            return False
        t, s, speed, stamp = measured
        end = float(self._plan.grid.s[-1])
        if s >= end - END_MARGIN or (s <= self._plan.grid.s[0] + 0.5 and speed < 0.1
                                     and self._plan.start is None):
            return False  # arrived, or not yet moving on its first plan: plan from the start
        params = self._params = self.params()
        if self._temperature:  # the motors as they are, the hotter side for both
            params = params.replace("motor", initial_temperature=max(self._temperature.values()))
        start, source = start_state(self._plan, t, s, speed)
        arrive = self._arrive_by(stamp, drop_past=True)
        if self._late is not None:  # the deadline is lost: arrive as early as possible
            arrive, params = None, params.replace("planner", epsilon=1.0)
        route = dataclasses.replace(self._route_input, arrive_by=arrive)
        self._solver.start(route, params, start=start, warm=self._plan)
        self._job = {"kind": "replanned", "reason": reason, "start_ns": stamp, "since":
                     time.monotonic(), "served": self._plan, "served_ns": self._start_ns,
                     "source": source}
        self._publish_status(self._route.header, "replanning", f"replanning: {reason}",
                             values={"reason": reason, "start_s_m": s, "start_speed_mps": speed})
        self.get_logger().info(f"replanning from s = {s:,.1f} m, v = {speed:.2f} m/s: {reason}")
        return True

    def _poll(self) -> None:
        if self._clock_wait and self._now_ns() != 0:
            self._start_plan()
        outcome = self._solver.poll()
        if outcome is None:
            return
        header, job = self._route.header, self._job
        self._job = {}
        if outcome[0] == "error":
            self.get_logger().error(outcome[2])
            if (job.get("kind") == "replanned" and outcome[1] == "infeasible"
                    and self._late is None and np.any(self._deadline_ns)):
                self._late = outcome[2]  # the deadline is lost: replan for the earliest arrival
                if self._replan_now(job["reason"]):
                    return
            if job.get("kind") == "replanned":  # the served plan stays: the aircraft drives it
                self._publish_status(header, outcome[1], f"replan failed, the plan stays: "
                                     f"{outcome[2]}", DiagnosticStatus.ERROR)
            else:
                self._publish_status(header, outcome[1], outcome[2], DiagnosticStatus.ERROR)
            return
        self._plan, self._start_ns = outcome[1], job.get("start_ns", self._now_ns())
        if job.get("kind") == "replanned":
            self._replans += 1
            self._latency_ms = (time.monotonic() - job["since"]) * 1e3
            old_t = (job["start_ns"] - job["served_ns"]) / 1e9
            jump = abs(float(self._plan.v[0]) - planned_speed(job["served"], old_t))
            late = {} if self._late is None else {
                "deadline": f"cannot be met, planned for the earliest arrival: {self._late}"}
            self._publish_plan(self._plan, self._latency_ms, "replanned",
                               f"replanned: {job['reason']}", stamp=job["start_ns"], values={
                                   "reason": job["reason"], "replans": self._replans,
                                   "speed_jump_mps": jump, "start_speed_from": job["source"],
                                   "start_s_m": float(self._plan.grid.s[0]), **late},
                               level=None if self._late is None else DiagnosticStatus.WARN)
        else:
            self._latency_ms = (time.monotonic() - self._since) * 1e3
            self._publish_plan(self._plan, self._latency_ms)

    def _publish_plan(self, plan: Plan, latency_ms: float, state: str = "planned",
                      message: str = "optimal", stamp: int | None = None,
                      values: dict | None = None, level: int | None = None) -> None:
        """Setpoints stamped at the plan's start (now, or the replan's state time), then the
        profile, markers and OK status."""
        header, frame = self._route.header, self.get_parameter("frame_id").value
        if stamp is None:
            now = self.get_clock().now().to_msg()
            self._start_ns = to_nanoseconds(now)
        else:
            now = Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
        self._pubs["setpoints"].publish(plan_to_setpoints(
            plan, self.get_parameter("output_period").value, frame, now))
        self._pubs["profile"].publish(plan_to_speed_profile(plan, header, now))
        self._pubs["markers"].publish(plan_markers(plan, Header(frame_id=frame, stamp=now)))
        self._publish_status(header, state, message, level, values={
            **plan_values(plan), "latency_ms": latency_ms, "setpoints_stamp": stamp_text(now),
            **(values or {})})
        s = plan.summary
        self.get_logger().info(f"{state} {plan.grid.s[-1] - plan.grid.s[0]:.0f} m: "
                               f"{s['travel_time_s']:.1f} s, {s['fuel_kg']:.3f} kg, solve "
                               f"{s['solve_time_s'] * 1e3:.0f} ms, latency {latency_ms:.0f} ms")

    def _clear_outputs(self, header: Header) -> None:
        """Empty setpoints and profile: a plan for another route never stays latched."""
        now = self.get_clock().now().to_msg()
        frame = self.get_parameter("frame_id").value
        self._pubs["setpoints"].publish(empty_setpoints(frame, now))
        self._pubs["profile"].publish(plan_to_speed_profile(None, header, now))
        self._pubs["markers"].publish(plan_markers(None, Header(frame_id=frame, stamp=now)))

    def _publish_status(self, header: Header, state: str, message: str,
                        level: int | None = None, values: dict | None = None) -> None:
        msg = plan_status(header, state, LEVEL.get(state, DiagnosticStatus.ERROR)
                          if level is None else level, message, values)
        self._pubs["status"].publish(msg)
        self._status = msg
        self._publish_diagnostics(msg)

    def _publish_diagnostics(self, msg: DiagnosticArray) -> None:
        if "diagnostics" in self._pubs:
            self._pubs["diagnostics"].publish(DiagnosticArray(
                header=Header(stamp=self.get_clock().now().to_msg()), status=msg.status))

    def _repeat_diagnostics(self) -> None:
        if self._status is not None:
            self._publish_diagnostics(self._status)
        else:
            self._publish_diagnostics(DiagnosticArray(status=[DiagnosticStatus(
                name=STATUS_NAME, hardware_id=NODE_NAME, level=DiagnosticStatus.OK,
                message="waiting for a route",
                values=[KeyValue(key="state", value="waiting")])]))


def main(args=None) -> None:
    run_node(PlannerNode, args)


if __name__ == "__main__":
    main()
