"""`mock_aircraft` lifecycle node: drives the published plan on the full nonlinear vehicle.

Follows the geometry the planner published (`speed_profile`: x, y and heading per grid pose)
with the `setpoints` of the same plan (setpoints.header.stamp equals the stamp of the first
speed_profile pose). A plan for the route it is driving, or one that starts where the aircraft is
(a replan of a route republished with new deadlines), continues from the aircraft's state
(indexed at sim time - setpoints.header.stamp); another plan, or any plan while idle or
arrived, restarts the run from the path's start. Reports ERROR in `tracking_status`
when the cross-track error exceeds `max_cross_track_error`, or when the plan is not for the
current `route` (its speed_profile header differs) for longer than MISMATCH_GRACE.

The node is the world's clock: simulated time starts at the wall-clock time at start-up, runs
`time_scale` times faster than the wall clock (idle too) and is published on `/clock`
(`publish_clock`); with `pause_while_planning` it stands still while the planner plans. All
stamps are simulated time. Disturbances (a hold, a motor derating, a resistive force) are
parameters. Publishes `odom`, `motor_temperature/left|right`, `fuel_used`, `tracking_status`
and the aircraft as an arrow on `aircraft_marker`.
"""

from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock
from rclpy.clock_type import ClockType
from rclpy.lifecycle import (
    LifecycleNode,
    LifecyclePublisher,
    LifecycleState,
    TransitionCallbackReturn,
)
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import Temperature
from std_msgs.msg import ColorRGBA, Float64, Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker

from ..errors import InputError
from ..sim.disturbances import Disturbances
from ..sim.tracking import MockAircraft, path_from_poses
from ..sim.vehicle import warm_up
from .convert import LATCHED, pose_heading, setpoints_to_reference, stamp_text, to_nanoseconds
from .parameters import (
    AUTOSTART,
    NULL,
    declare_core_parameters,
    declare_node_parameters,
    from_ros,
    read_params,
    validate_changes,
)
from .runner import run_node

SECTIONS = ("aircraft", "motor", "apu")  # the vehicle; the path comes from the planner
TICK = 0.02  # s of wall time per timer tick
TICK_BUDGET = 0.2  # s: the most wall time one tick may simulate, so the executor stays live
CONTINUE_DISTANCE = 10.0  # m: a plan starting this close to the aircraft continues its run
MISMATCH_GRACE = 0.5  # s of wall time a plan may lag a new route before it is an ERROR
STATUS_NAME = "mock_aircraft: tracking"
PLANNING = ("planning", "replanning")  # plan_status states during which the world may wait
STAMP_SKEW = 1.0  # s: a continued plan stamped further from sim time than this is logged
DISTURBANCES = {  # parameter: (default, description)
    "hold_s": (NULL, "route s [m] (driven since the route's start) where ground control "
               "stops the aircraft; 'null' for no hold"),
    "hold_duration": (0.0, "time [s] the aircraft is held at hold_s"),
    "derate_time": (NULL, "run time [s] from which the motor torque is derated; 'null': never"),
    "derate_factor": (1.0, "k in (0, 1]: the torque bound is k motor.torque_max from "
                      "derate_time"),
    "resistive_force": (0.0, "constant force [N] along -x body (headwind or upslope)"),
}


def _range(lo, hi, text):
    return ParameterDescriptor(description=text, floating_point_range=[
        FloatingPointRange(from_value=lo, to_value=hi)])


def _starts_at(profile: Path, mock: MockAircraft) -> bool:
    """The plan starts where the aircraft is (a replan of a route republished with new
    deadlines), within CONTINUE_DISTANCE."""
    p = profile.poses[0].pose.position
    return math.hypot(p.x - mock.state.x, p.y - mock.state.y) <= CONTINUE_DISTANCE


def _same_header(a, b) -> bool:
    return a.frame_id == b.frame_id and to_nanoseconds(a.stamp) == to_nanoseconds(b.stamp)


def _time(nanoseconds: int) -> Time:
    sec, nanosec = divmod(nanoseconds, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def disturbances_from(values: dict) -> Disturbances:
    """Disturbances from parameter values ('null' for None, integers as floats); InputError
    naming the parameter."""
    def number(name):
        value = from_ros(values[name])
        if isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        return value

    return Disturbances(**{name: number(name) for name in DISTURBANCES})


class MockAircraftNode(LifecycleNode):
    """The simulated aircraft and the world's clock, as a managed (lifecycle) node.

    Subscribes (while active): `route` (nav_msgs/Path, only its header), `speed_profile`
    (nav_msgs/Path, the geometry to follow), `setpoints` (trajectory_msgs/JointTrajectory:
    left and right torque N m, nose gear force N) and `plan_status`
    (diagnostic_msgs/DiagnosticArray).
    Publishes (lifecycle publishers): `/clock` (rosgraph_msgs/Clock, the simulated time,
    every tick), and every 1 / `publish_rate_hz` simulated s `odom` (nav_msgs/Odometry, m and
    m/s), `motor_temperature/left|right` (sensor_msgs/Temperature, degC), `fuel_used`
    (std_msgs/Float64, kg), `tracking_status` (diagnostic_msgs/DiagnosticArray, latched) and
    `aircraft_marker` (visualization_msgs/Marker).
    Parameters: the vehicle's core parameters (`aircraft.*`, `motor.*`, `apu.*`),
    `time_scale` (simulated s per wall s), `rate_hz` (RK4 rate, Hz), `publish_rate_hz` (Hz),
    `max_cross_track_error` m, `frame_id`, `publish_clock`, `pause_while_planning`, the
    disturbances (`hold_s` m, `hold_duration` s, `derate_time` s, `derate_factor`,
    `resistive_force` N) and `autostart` (configure and activate at start-up, read only).

    configure checks the disturbances and creates the lifecycle publishers and the simulation
    tick's timer (cancelled); activate subscribes, starts the tick and enables the publishers
    (the base class); deactivate stops the tick, unsubscribes and disables them; cleanup and
    shutdown destroy them (cleanup also forgets the plan and the run). Inactive, the node
    publishes nothing and simulated time stands still (it resumes where it stopped, never
    jumping back). With `autostart` (the default) the node configures and activates itself in
    its constructor, so /clock runs from start-up without a lifecycle manager (a planner on
    use_sim_time waits for it, and neither the launch file nor taxi-demo runs a manager).
    """

    def __init__(self, **kwargs):
        super().__init__("mock_aircraft", **kwargs)
        declare_core_parameters(self, SECTIONS)
        self.declare_parameter("time_scale", 1.0, _range(0.01, 10000.0,
                               "simulated seconds per wall second"))
        self.declare_parameter("rate_hz", 100.0, _range(10.0, 1000.0, "RK4 rate [Hz]"))
        self.declare_parameter("publish_rate_hz", 10.0, _range(0.1, 100.0,
                               "odom / status rate in simulated time [Hz]"))
        self.declare_parameter("max_cross_track_error", 5.0, _range(
            0.01, 1000.0, "cross-track error [m] above which tracking_status is ERROR"))
        self.declare_parameter("frame_id", "map", ParameterDescriptor(
            description="frame of the odometry"))
        self.declare_parameter("publish_clock", True, ParameterDescriptor(
            description="publish the simulated time on /clock"))
        self.declare_parameter("pause_while_planning", False, ParameterDescriptor(
            description="simulated time stands still until plan_status has said anything, "
            "while it says planning or replanning, and until it answers the current route"))
        for name, (default, text) in DISTURBANCES.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text,
                                                                      dynamic_typing=True))
        declare_node_parameters(self, {"autostart": AUTOSTART})
        self.disturbances = Disturbances()  # configure reads the parameters' own
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._pub: dict[str, LifecyclePublisher] = {}  # from configure to cleanup
        self._timer: Timer | None = None  # the tick (created cancelled), configure to cleanup
        self._sub: list | None = None  # the subscriptions, while active
        self._forget()
        self._next_publish = 0.0
        self._epoch_ns = time.time_ns()  # simulated time starts at the wall clock's
        self._sim_s = 0.0  # simulated seconds since _epoch_ns
        self._run_start_ns = self._epoch_ns
        self._configure_error = ""
        autostart = self.get_parameter("autostart").value
        if autostart and self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            raise InputError(self._configure_error)  # the caller reports it
        warm_up()  # while a signal still exits at once (ros.runner), not on the first tick
        if autostart:
            self.trigger_activate()

    def _forget(self) -> None:
        """No route, plan or run (at construction and cleanup)."""
        self.route_header = None  # the current route's header, once one was seen
        self.profile: Path | None = None
        self.setpoints: JointTrajectory | None = None
        self.mock: MockAircraft | None = None
        self.diverged: str | None = None
        self._driving: Header | None = None  # the route header of the plan being driven
        self._driven_stamp: int | None = None  # setpoints stamp (ns) of the plan being driven
        self._plan_state: tuple[str, str] | None = None  # plan_status (state, route_stamp)
        self._mismatch_since: float | None = None

    # lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Check the disturbances; create the publishers and the (cancelled) tick. Bad
        parameters fail the transition quietly (autostart raises InputError)."""
        try:
            self.disturbances = disturbances_from(self._disturbance_values())
        except InputError as exc:
            self._configure_error = str(exc)
            return TransitionCallbackReturn.FAILURE
        publisher = self.create_lifecycle_publisher
        self._pub = {"odom": publisher(Odometry, "odom", 10),
                     **{side: publisher(Temperature, f"motor_temperature/{side}", 10)
                        for side in ("left", "right")},
                     "fuel": publisher(Float64, "fuel_used", 10),
                     "status": publisher(DiagnosticArray, "tracking_status", LATCHED),
                     "marker": publisher(Marker, "aircraft_marker", 10),
                     "clock": publisher(ClockMessage, "/clock", 10)}
        # the steady clock: this node makes the simulated time, whatever use_sim_time says
        self._timer = self.create_timer(TICK, self._tick, autostart=False,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Subscribe and start the tick; the base class enables the publishers.

        The subscriptions live only while active (not from configure): their callbacks
        publish tracking_status and start runs, which an inactive node must not do. The
        inputs are latched, so on re-activation the current plan arrives again and a run
        of it that was under way continues."""
        self._sub = [
            self.create_subscription(Path, "route", self._on_route, LATCHED),
            self.create_subscription(Path, "speed_profile", self._on_profile, LATCHED),
            self.create_subscription(JointTrajectory, "setpoints", self._on_setpoints,
                                     LATCHED),
            self.create_subscription(DiagnosticArray, "plan_status", self._on_plan_status,
                                     LATCHED)]
        if self._timer is not None:
            self._timer.reset()
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        self._forget()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._stop()
        self._release()
        return super().on_shutdown(state)

    def _stop(self) -> None:
        """Stop the tick and unsubscribe: no callback runs until the next activate."""
        if self._timer is not None:
            self._timer.cancel()
        for sub in self._sub or ():
            self.destroy_subscription(sub)
        self._sub = None

    def _release(self) -> None:
        """Destroy what configure made: the tick and the publishers."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        for pub in self._pub.values():
            self.destroy_lifecycle_publisher(pub)
        self._pub = {}

    # parameters --------------------------------------------------------------------------
    def _disturbance_values(self, changes=()) -> dict:
        values = {name: self.get_parameter(name).value for name in DISTURBANCES}
        values.update({p.name: p.value for p in changes if p.name in DISTURBANCES})
        return values

    def _validate(self, changes) -> SetParametersResult:
        try:
            disturbances_from(self._disturbance_values(changes))
        except InputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return validate_changes(self, changes, SECTIONS)

    def _on_parameters_set(self, changes) -> None:
        if any(p.name in DISTURBANCES for p in changes):
            self.disturbances = disturbances_from(self._disturbance_values())
            if self.mock is not None:
                self.mock.set_disturbances(self.disturbances)

    # simulated time ----------------------------------------------------------------------
    def sim_nanoseconds(self) -> int:
        return self._epoch_ns + int(round(self._sim_s * 1e9))

    def sim_stamp(self) -> Time:
        return _time(self.sim_nanoseconds())

    def paused(self) -> bool:
        """pause_while_planning, and the planner has not said anything yet, is planning, or
        has not answered the current route."""
        if not self.get_parameter("pause_while_planning").value:
            return False
        if self._plan_state is None or self._plan_state[0] in PLANNING:
            return True
        return self.route_header is not None and self._plan_state[1] != stamp_text(
            self.route_header.stamp)

    # inputs ------------------------------------------------------------------------------
    def _on_route(self, msg: Path) -> None:
        self.route_header = msg.header  # checked against the plan's in _tick

    def _on_plan_status(self, msg: DiagnosticArray) -> None:
        if msg.status:
            values = {kv.key: kv.value for kv in msg.status[0].values}
            self._plan_state = (values.get("state", ""), values.get("route_stamp", ""))

    def _on_profile(self, msg: Path) -> None:
        self.profile = msg
        self._update()

    def _on_setpoints(self, msg: JointTrajectory) -> None:
        self.setpoints = msg
        self._update()

    def _update(self) -> None:
        """Drive the plan once setpoints and speed_profile are one plan: continue on the same
        route, else restart. Empty setpoints stop it; a half-arrived plan keeps the old one."""
        sp, prof = self.setpoints, self.profile
        if sp is None or not sp.points:
            self.mock, self._driven_stamp = None, None
            self._idle("waiting for a plan")
            return
        stamp = to_nanoseconds(sp.header.stamp)
        if prof is None or len(prof.poses) < 2 or to_nanoseconds(
                prof.poses[0].header.stamp) != stamp:
            if self.mock is None:
                self._idle("waiting for the speed_profile of these setpoints")
            return
        if self.mock is not None and stamp == self._driven_stamp:
            return  # this plan is being driven already
        try:
            reference = setpoints_to_reference(sp)
            path = path_from_poses([p.pose.position.x for p in prof.poses],
                                   [p.pose.position.y for p in prof.poses],
                                   [pose_heading(p.pose) for p in prof.poses])
        except (InputError, ValueError) as exc:
            self.mock, self._driven_stamp = None, None
            self._idle(f"unusable plan: {exc}", DiagnosticStatus.ERROR)
            return
        mock = self.mock
        if mock is not None and not mock.arrived and self._driving is not None and (
                _same_header(prof.header, self._driving) or _starts_at(prof, mock)):
            offset = (self.sim_nanoseconds() - stamp) * 1e-9
            if not -STAMP_SKEW <= offset <= reference.duration:
                self.get_logger().warning(
                    f"setpoints stamped {offset:+.1f} s before the simulated time: indexed "
                    f"at {min(max(offset, 0.0), reference.duration):.1f} s (is the planner "
                    f"on use_sim_time?)")
            mock.follow(path, reference, offset)
            self.get_logger().info(f"following a new {reference.duration:.1f} s plan from "
                                   f"s = {mock.route_s:.0f} m (plan {mock.plans})")
        else:
            self.mock = MockAircraft(read_params(self, SECTIONS), path, reference,
                                     rate_hz=self.get_parameter("rate_hz").value,
                                     disturbances=self.disturbances)
            self.diverged, self._next_publish = None, 0.0
            self._run_start_ns = self.sim_nanoseconds()
            self.get_logger().info(f"driving a {reference.duration:.1f} s plan")
        self._driving, self._driven_stamp = prof.header, stamp

    def _foreign(self) -> str | None:
        """Why the plan is not for the current route, or None."""
        if self.route_header is None or self.profile is None or _same_header(
                self.profile.header, self.route_header):
            return None
        return (f"setpoints for another route: the plan is for the route stamped "
                f"{stamp_text(self.profile.header.stamp)}, the current route is stamped "
                f"{stamp_text(self.route_header.stamp)}")

    def _idle(self, message: str, level: int = DiagnosticStatus.OK) -> None:
        self._publish_status(level, message, {"state": "idle"})

    def _check_route(self) -> bool:
        """True if the plan may be driven; after MISMATCH_GRACE a foreign plan is an ERROR."""
        reason = self._foreign()
        if reason is None:
            self._mismatch_since = None
            return True
        now = time.monotonic()
        if self._mismatch_since is None:
            self._mismatch_since = now
        elif now - self._mismatch_since > MISMATCH_GRACE and self.mock is not None:
            self.get_logger().error(reason)
            self._publish_status(DiagnosticStatus.ERROR, reason, {"state": "stopped"})
            self.mock, self._driven_stamp = None, None
        return False

    # simulation --------------------------------------------------------------------------
    def _tick(self) -> None:
        if self.paused():
            self._publish_clock()  # standing still, for late joiners
            return
        span = self.get_parameter("time_scale").value * TICK
        mock = self.mock
        if mock is None or mock.arrived or not self._check_route():
            self._sim_s += span
            self._publish_clock()
            return
        target = self._sim_s + span
        period = 1.0 / self.get_parameter("publish_rate_hz").value
        deadline = time.monotonic() + TICK_BUDGET
        while self._sim_s < target and not mock.arrived and time.monotonic() < deadline:
            mock.step()
            self._sim_s += mock.dt
            if mock.time >= self._next_publish:
                self._publish_clock()
                self._publish(mock)
                self._next_publish = mock.time + period
        self._publish_clock()
        if mock.arrived:
            self._publish(mock)
            s = mock.summary()
            self.get_logger().info(f"arrived after {s['travel_time_s']:.1f} s, fuel "
                                   f"{s['fuel_kg']:.3f} kg, max cross-track "
                                   f"{s['max_cross_track_error_m']:.2f} m")

    def _publish_clock(self) -> None:
        if self.get_parameter("publish_clock").value:
            self._pub["clock"].publish(ClockMessage(clock=self.sim_stamp()))

    def _publish(self, mock: MockAircraft) -> None:
        st, now = mock.state, self.sim_stamp()
        frame = self.get_parameter("frame_id").value
        odom = Odometry()
        odom.header.stamp, odom.header.frame_id, odom.child_frame_id = now, frame, "base_link"
        odom.pose.pose.position.x, odom.pose.pose.position.y = st.x, st.y
        odom.pose.pose.orientation.z = math.sin(st.psi / 2)
        odom.pose.pose.orientation.w = math.cos(st.psi / 2)
        odom.twist.twist.linear.x, odom.twist.twist.linear.y = st.vx, st.vy
        odom.twist.twist.angular.z = st.r
        self._pub["odom"].publish(odom)
        for side, theta in (("left", st.theta_l), ("right", st.theta_r)):
            self._pub[side].publish(Temperature(header=odom.header, temperature=theta))
        self._pub["fuel"].publish(Float64(data=st.fuel))
        summary = mock.summary()
        limit = self.get_parameter("max_cross_track_error").value
        if self.diverged is None and abs(mock.cross_track) > limit:
            self.diverged = (f"diverged: cross-track error {abs(mock.cross_track):.2f} m > "
                             f"{limit:g} m at s = {mock.route_s:.0f} m, t = {mock.time:.1f} s")
            self.get_logger().error(self.diverged)
        hold = mock.hold
        state = "arrived" if mock.arrived else "held" if hold is not None and hold.held \
            else "driving"
        values = {"state": state, "sim_time_s": mock.time,
                  "run_started_stamp": stamp_text(_time(self._run_start_ns)),
                  "along_track_s_m": mock.route_s,
                  "cross_track_error_m": mock.cross_track,
                  "along_track_error_m": mock.along_error,
                  "max_cross_track_error_m": summary["max_cross_track_error_m"],
                  "arrived": mock.arrived, "travel_time_s": summary["travel_time_s"],
                  "fuel_kg": st.fuel, "fuel_drive_kg": summary["fuel_drive_kg"],
                  "final_position_error_m": summary["final_position_error_m"],
                  "max_temperature_left_c": mock.max_temperature[0],
                  "max_temperature_right_c": mock.max_temperature[1],
                  "plans": mock.plans, "torque_limit_nm": summary["torque_limit_nm"],
                  "hold_state": "none" if hold is None else
                  "braking" if hold.braking else hold.phase,
                  "hold_started_s": summary["hold_started_s"],
                  "hold_released_s": summary["hold_released_s"],
                  "hold_stopped_at_m": summary["hold_stopped_at_m"]}
        message = values["state"] if self.diverged is None else self.diverged
        self._publish_status(DiagnosticStatus.OK if self.diverged is None
                             else DiagnosticStatus.ERROR, message, values)
        self._pub["marker"].publish(self._marker(odom))

    def _marker(self, odom: Odometry) -> Marker:
        m = Marker(header=odom.header, ns="mock_aircraft", id=0, type=Marker.ARROW,
                   action=Marker.ADD, pose=odom.pose.pose, color=ColorRGBA(r=0.2, g=0.4, b=1.0,
                                                                            a=1.0))
        m.scale.x, m.scale.y, m.scale.z = 37.6, 4.0, 4.0  # arrow: A320 length, shaft, head
        return m

    def _publish_status(self, level: int, message: str, values: dict) -> None:
        values = dict(values)
        if self.setpoints is not None:
            values["setpoints_stamp"] = stamp_text(self.setpoints.header.stamp)
        if self.profile is not None:
            values["route_stamp"] = stamp_text(self.profile.header.stamp)
        status = DiagnosticStatus(name=STATUS_NAME, hardware_id="mock_aircraft", level=level,
                                  message=message,
                                  values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        header = Header(stamp=self.sim_stamp(), frame_id=self.get_parameter("frame_id").value)
        self._pub["status"].publish(DiagnosticArray(header=header, status=[status]))


def main(args=None) -> None:
    run_node(MockAircraftNode, args)


if __name__ == "__main__":
    main()
