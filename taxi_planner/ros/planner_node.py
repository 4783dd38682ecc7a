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

Replanning (taxi_planner.plan.replan): every replan_period the latest odometry is
measured against the served plan; when it is off by more than the tolerances, the rest of
the route is planned from the measured state (warm-started from the served plan), and
published stamped with the odometry's time. A parameter change, or a new route message with
the same vertices (new deadlines), while the aircraft drives, replans the same way.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.timer import Timer
from sensor_msgs.msg import Temperature
from std_msgs.msg import Header

from ..errors import InputError
from ..params import NODE_NAME, SECTIONS, Params
from ..plan import Plan  # the core, imported before the node spins: no callback waits on it
from ..plan.replan import (
    Tolerances,
    along_track,
    last_deadline,
    planned_speed,
    replan_params,
    replan_reason,
    replans_here,
    start_state,
)
from ..route.load import RouteInput
from ..route.schedule import StartState
from .convert import (
    LATCHED,
    VOLATILE,
    deadlines_after,
    path_to_route,
    plan_values,
    stamp_text,
    to_nanoseconds,
    valid_motor_temperature,
)
from .outputs import PlanOutputs
from .parameters import (
    PLANNER_PARAMETERS,
    check_params,
    declare_core_parameters,
    declare_node_parameters,
    read_params,
    validate_changes,
)
from .runner import run_node
from .solve_worker import Job, Outcome, Replan, SolveProcess

POLL = 0.05  # s: how often the solve process is checked
DIAGNOSTICS_PERIOD = 1.0  # s: /diagnostics repeats the latest status this often
DURABILITY = {"transient_local": LATCHED, "volatile": VOLATILE}
NODE_DEFAULTS = {"planner.end_speed": 0.0}  # setpoints end at rest, as trajectory consumers expect
OUTPUT_ONLY = ("output_period",)  # changing these re-publishes the plan without a solve
# s: odometry stamped farther from the node's clock (stale, or a simulator on a clock of its
# own) neither triggers nor seeds a replan
ODOM_FRESH = 2.0
ROUTE_INPUT = ("frame_id", "start_s")  # changing these re-reads the route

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
        declare_node_parameters(self, PLANNER_PARAMETERS)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._solver: SolveProcess | None = None  # from configure to cleanup
        self._sub: list | None = None  # the subscriptions, while active
        self._out: PlanOutputs | None = None  # the lifecycle publishers, configure to cleanup
        self._periodic: list[Timer] = []  # the timers (created cancelled), from configure
        self._route: Path | None = None  # the current route message
        self._route_input: RouteInput | None = None  # its vertices, each one's deadline (ns):
        self._deadline_ns = np.zeros(0, dtype=np.int64)  # ROS time, 0 none
        self._start_ns = 0  # ROS time (ns) of the served plan's t = 0, its setpoints' stamp
        self._job: Job | None = None  # the solve in flight
        self._odom: tuple | None = None  # (stamp ns, x, y, speed), the latest odometry
        self._temperature: dict[str, float] = {}  # degC per side, the latest measured
        self._last_check = -math.inf  # s (node clock) of the last replan check
        self._replans = 0
        self._late: str | None = None  # why the route's deadlines can no longer be met
        self._clock_wait = False  # a route waits for the simulated clock to start
        self._since = 0.0  # time.monotonic() of the route or change being planned
        self._params: Params | None = None  # the parameters of the current route's plan
        self._plan: Plan | None = None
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
        self._out = PlanOutputs(self)
        # the solve is polled on the steady clock: with use_sim_time a simulator may hold its
        # clock while a plan is being made; the replan check runs on the node's clock
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._periodic = [
            self.create_timer(POLL, self._poll, clock=steady, autostart=False),
            self.create_timer(DIAGNOSTICS_PERIOD, self._outputs.repeat_diagnostics,
                              clock=steady, autostart=False),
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
                                     self._temperature_of(side), VOLATILE)
            for side in ("left", "right")]
        for timer in self._periodic:
            timer.reset()
        self._outputs.status = None  # /diagnostics says "waiting for a route" until a plan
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
            self._outputs.publish_status(route.header, "inactive", "deactivated: no plan served")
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
        self._route, self._plan, self._params, self._job = None, None, None, None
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
        if self._out is not None:
            self._out.destroy()
            self._out = None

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
                and self._replan_now("parameters changed", forced=True):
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
        self._outputs.error("route subscription", text)

    def _on_route(self, msg: Path) -> None:
        if self._solve.busy and self._job is not None and self._job.replan is None:
            self._outputs.publish_status(
                self._current.header, "superseded",
                f"superseded by the route stamped {stamp_text(msg.header.stamp)}")
        if self._same_vertices(msg):  # new deadlines for the route being driven
            self._route = msg
            self._route_input, self._deadline_ns = path_to_route(
                msg, self.get_parameter("frame_id").value)
            self._late = None
            if self._replan_now("new deadlines", forced=True):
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

    def _temperature_of(self, side: str) -> Callable[[Temperature], None]:
        """The callback that keeps the measured temperature (degC) of one side's motor."""
        def keep(msg: Temperature) -> None:
            if valid_motor_temperature(msg.temperature):  # a replan starts from it
                self._temperature[side] = msg.temperature
        return keep

    def _on_odom(self, msg: Odometry) -> None:
        v = msg.twist.twist.linear
        self._odom = (to_nanoseconds(msg.header.stamp), msg.pose.pose.position.x,
                      msg.pose.pose.position.y, math.hypot(v.x, v.y))

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _start_plan(self) -> None:
        """Cancel any solve, clear the latched plan, check the route and start its solve."""
        header = self._current.header
        self._solve.cancel()
        self._plan, self._params, self._job, self._late = None, self.params(), None, None
        self._clear_outputs(header)
        start_ns = self._now_ns()
        if start_ns == 0:  # use_sim_time and no /clock yet: plan once the clock runs
            self._clock_wait = True
            self._outputs.publish_status(header, "planning", "waiting for the clock (use_sim_time)")
            return
        self._clock_wait = False
        try:
            self._route_input, self._deadline_ns = path_to_route(
                self._route, self.get_parameter("frame_id").value)
            arrive = deadlines_after(self._deadline_ns, start_ns, drop_past=False)
            if arrive is not None and np.any(arrive <= 0):
                k = int(np.flatnonzero(arrive <= 0)[0])
                raise InputError(f"route: pose {k}: deadline {-arrive[k]:.1f} s in the past")
        except InputError as exc:
            self._outputs.publish_status(header, "rejected", str(exc), DiagnosticStatus.ERROR)
            return
        route = dataclasses.replace(self._route_input, arrive_by=arrive)
        self._job = Job(start_ns=start_ns, since=self._since)
        start_s = self.get_parameter("start_s").value
        self._solve.start(route, self._params,
                           start=StartState(s=start_s) if start_s > 0 else None)
        self._outputs.publish_status(header, "planning", "planning")
        due = "" if arrive is None else f", last deadline in {np.nanmax(arrive):.1f} s"
        self.get_logger().info(f"planning the route stamped {stamp_text(header.stamp)} "
                               f"({len(self._current.poses)} poses{due})")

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
        if (period <= 0 or self._plan is None or self._solve.busy
                or now - self._last_check < period):
            return
        self._last_check = now
        measured = self._measured()
        if measured is None:
            return
        t, s, speed, stamp = measured
        tol = Tolerances(self.get_parameter("replan_time_tolerance").value,
                         self.get_parameter("replan_distance_tolerance").value)
        arrive = None if self._late else deadlines_after(self._deadline_ns, self._start_ns,
                                                         drop_past=True)
        reason = replan_reason(self._plan, t, s, tol, last_deadline(arrive), speed)
        if reason is not None:
            self._replan_now(reason)

    def _replan_now(self, reason: str, forced: bool = False) -> bool:
        """Replan the rest of the route from the measured state; False if the aircraft is not
        driving the served plan (then the caller plans from the start). forced: asked for by
        a change of the route or the parameters, which replans even with replan_period 0."""
        if self.get_parameter("replan_period").value <= 0 and not forced:
            return False
        measured, plan, vertices = self._measured(), self._plan, self._route_input
        if measured is None or plan is None or vertices is None:
            return False
        t, s, speed, stamp = measured
        if not replans_here(plan, s, speed):
            return False  # arrived, or not yet moving on its first plan: plan from the start
        self._params = self.params()
        params = replan_params(self._params, self._temperature, self._late is not None)
        start, source = start_state(plan, t, s, speed)
        arrive = None if self._late is not None else deadlines_after(
            self._deadline_ns, stamp, drop_past=True)
        route = dataclasses.replace(vertices, arrive_by=arrive)
        self._solve.start(route, params, start=start, warm=plan)
        self._job = Job(start_ns=stamp, since=time.monotonic(), replan=Replan(
            reason=reason, served=plan, served_ns=self._start_ns, source=source,
            forced=forced))
        self._outputs.publish_status(self._current.header, "replanning",
                                     f"replanning: {reason}", values={
                                         "reason": reason, "start_s_m": s,
                                         "start_speed_mps": speed})
        self.get_logger().info(f"replanning from s = {s:,.1f} m, v = {speed:.2f} m/s: {reason}")
        return True

    def _poll(self) -> None:
        if self._clock_wait and self._now_ns() != 0:
            self._start_plan()
        outcome = self._solve.poll()
        if outcome is None:
            return
        job, self._job = self._job, None
        if outcome.plan is None:
            self._failed(outcome, job)
            return
        self._plan = outcome.plan
        self._start_ns = self._now_ns() if job is None else job.start_ns
        if job is None or job.replan is None:
            self._latency_ms = (time.monotonic() - self._since) * 1e3
            self._publish_plan(self._plan, self._latency_ms)
            return
        self._replans += 1
        self._latency_ms = (time.monotonic() - job.since) * 1e3
        replan = job.replan
        old_t = (job.start_ns - replan.served_ns) / 1e9
        jump = abs(float(self._plan.v[0]) - planned_speed(replan.served, old_t))
        late = {} if self._late is None else {
            "deadline": f"cannot be met, planned for the earliest arrival: {self._late}"}
        self._publish_plan(self._plan, self._latency_ms, "replanned",
                           f"replanned: {replan.reason}", stamp=job.start_ns, values={
                               "reason": replan.reason, "replans": self._replans,
                               "speed_jump_mps": jump, "start_speed_from": replan.source,
                               "start_s_m": float(self._plan.grid.s[0]), **late},
                           level=None if self._late is None else DiagnosticStatus.WARN)

    def _failed(self, outcome: Outcome, job: Job | None) -> None:
        """A solve without a plan: its error status. A replan that finds the deadline lost
        replans for the earliest arrival; a failed replan keeps the served plan."""
        header, replan = self._current.header, None if job is None else job.replan
        self.get_logger().error(outcome.message)
        if (replan is not None and outcome.error == "infeasible" and self._late is None
                and np.any(self._deadline_ns)):
            self._late = outcome.message  # the deadline is lost: replan, earliest arrival
            if self._replan_now(replan.reason, forced=replan.forced):
                return
        if replan is not None:  # the served plan stays: the aircraft drives it
            self._outputs.publish_status(header, outcome.error, "replan failed, the plan "
                                         f"stays: {outcome.message}", DiagnosticStatus.ERROR)
        else:
            self._outputs.publish_status(header, outcome.error, outcome.message,
                                         DiagnosticStatus.ERROR)

    def _publish_plan(self, plan: Plan, latency_ms: float, state: str = "planned",
                      message: str = "optimal", stamp: int | None = None,
                      values: dict | None = None, level: int | None = None) -> None:
        """Setpoints stamped at the plan's start (now, or the replan's state time), then the
        profile, markers and OK status."""
        header, frame = self._current.header, self.get_parameter("frame_id").value
        if stamp is None:
            now = self.get_clock().now().to_msg()
            self._start_ns = to_nanoseconds(now)
        else:
            now = Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
        self._outputs.plan(plan, header, frame, self.get_parameter("output_period").value, now)
        self._outputs.publish_status(header, state, message, level, values={
            **plan_values(plan), "latency_ms": latency_ms, "setpoints_stamp": stamp_text(now),
            **(values or {})})
        s = plan.summary
        self.get_logger().info(f"{state} {plan.grid.s[-1] - plan.grid.s[0]:.0f} m: "
                               f"{s['travel_time_s']:.1f} s, {s['fuel_kg']:.3f} kg, solve "
                               f"{s['solve_time_s'] * 1e3:.0f} ms, latency {latency_ms:.0f} ms")

    def _clear_outputs(self, header: Header) -> None:
        self._outputs.clear(header, self.get_parameter("frame_id").value,
                            self.get_clock().now().to_msg())

    # what exists only between configure and cleanup, and the route while one is held
    @property
    def _outputs(self) -> PlanOutputs:
        assert self._out is not None, "the publishers exist from configure to cleanup"
        return self._out

    @property
    def _solve(self) -> SolveProcess:
        assert self._solver is not None, "the solve process exists from configure to cleanup"
        return self._solver

    @property
    def _current(self) -> Path:
        assert self._route is not None, "called only while a route is held"
        return self._route


def main(args=None) -> None:
    run_node(PlannerNode, args)


if __name__ == "__main__":
    main()
