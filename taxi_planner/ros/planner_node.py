"""`planner` lifecycle node (name taxi_planner): route in, setpoints, speed profile and status out.

Every core parameter is a ROS parameter (`aircraft.mass`, ...), plus `output_period`,
`frame_id`, `route_durability` and `autostart`. configure checks the parameters and starts the
solve process; activate subscribes to `route`; deactivate unsubscribes and clears the latched
plan. Each solve runs in a child process (solve_worker) that a newer route, a parameter change
or shutdown kills, so only the newest route's plan is ever published.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..errors import InputError
from ..params import NODE_NAME, SECTIONS, Params
from ..plan import Plan  # with cvxpy: imported before the node spins, so no callback waits on it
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
)
from .parameters import check_params, declare_core_parameters, read_params, validate_changes
from .runner import run_node
from .solve_worker import SolveProcess

POLL = 0.05  # s: how often the solve process is checked
DIAGNOSTICS_PERIOD = 1.0  # s: /diagnostics repeats the latest status this often
DURABILITY = {"transient_local": LATCHED, "volatile": VOLATILE}
NODE_DEFAULTS = {"planner.end_speed": 0.0}  # setpoints end at rest, as trajectory consumers expect
OUTPUT_ONLY = ("output_period",)  # changing these re-publishes the plan without a solve
ROUTE_INPUT = ("frame_id",)  # changing these re-reads the route
LEVEL = {"planning": DiagnosticStatus.OK, "planned": DiagnosticStatus.OK,
         "superseded": DiagnosticStatus.WARN, "inactive": DiagnosticStatus.WARN}


class PlannerNode(LifecycleNode):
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
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self._solver: SolveProcess | None = None
        self._active = False
        self._sub = None
        self._pubs: dict = {}
        self._route: Path | None = None  # the current route message
        self._since = 0.0  # time.monotonic() of the route or change being planned
        self._params: Params | None = None  # the parameters of the current route's plan
        self._plan: Plan | None = None
        self._status: DiagnosticArray | None = None
        self._latency_ms = 0.0
        self._configure_error = ""
        self.create_timer(POLL, self._poll)
        self.create_timer(DIAGNOSTICS_PERIOD, self._repeat_diagnostics)
        if self.get_parameter("autostart").value:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise InputError(self._configure_error)
            self.trigger_activate()

    # lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state) -> TransitionCallbackReturn:
        try:
            check_params(self)
            if not self.get_parameter("frame_id").value:
                raise InputError("frame_id must not be empty")
            if self.get_parameter("route_durability").value not in DURABILITY:
                raise InputError(f"route_durability = "
                                 f"{self.get_parameter('route_durability').value!r} is not "
                                 f"one of {', '.join(DURABILITY)}")
        except InputError as exc:
            self._configure_error = f"{NODE_NAME}: {exc}"
            self.get_logger().error(f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._pubs = {
            "setpoints": self.create_publisher(JointTrajectory, "setpoints", LATCHED),
            "profile": self.create_publisher(Path, "speed_profile", LATCHED),
            "status": self.create_publisher(DiagnosticArray, "plan_status", LATCHED),
            "markers": self.create_publisher(MarkerArray, "plan_markers", LATCHED),
            "diagnostics": self.create_publisher(DiagnosticArray, "/diagnostics", VOLATILE),
        }
        self._solver = SolveProcess()
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state) -> TransitionCallbackReturn:
        self._active = True
        qos = DURABILITY[self.get_parameter("route_durability").value]
        self._sub = self.create_subscription(
            Path, "route", self._on_route, qos,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._incompatible))
        self.get_logger().info(
            f"ready: waiting for routes (frame {self.get_parameter('frame_id').value}, "
            f"output_period {self.get_parameter('output_period').value} s)")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state) -> TransitionCallbackReturn:
        self._active = False
        self.destroy_subscription(self._sub)
        self._sub = None
        self._solver.cancel()
        if self._route is not None:
            self._clear_outputs(self._route.header)
            self._publish_status(self._route.header, "inactive", "deactivated: no plan served")
        self._route, self._plan, self._params = None, None, None
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state) -> TransitionCallbackReturn:
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state) -> TransitionCallbackReturn:
        self._active = False
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _close_solver(self) -> None:
        if self._solver is not None:
            self._solver.close()
            self._solver = None

    def _release(self) -> None:
        self._close_solver()
        for pub in self._pubs.values():
            self.destroy_publisher(pub)
        self._pubs = {}

    def destroy_node(self):
        self._close_solver()
        return super().destroy_node()

    # parameters --------------------------------------------------------------------------
    def params(self) -> Params:
        return read_params(self)

    def _validate(self, changes) -> SetParametersResult:
        for p in changes:
            if p.name == "frame_id" and not p.value:
                return SetParametersResult(successful=False, reason="frame_id must not be empty")
        return validate_changes(self, changes)

    def _on_parameters_set(self, changes) -> None:
        if not self._active or self._route is None:
            return
        names = {p.name for p in changes}
        core = any(n.partition(".")[0] in SECTIONS for n in names)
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
        if not self._active:
            return
        if self._solver.busy:
            self._publish_status(self._route.header, "superseded",
                                 f"superseded by the route stamped {stamp_text(msg.header.stamp)}")
        self._route, self._since = msg, time.monotonic()
        self._start_plan()

    def _start_plan(self) -> None:
        """Cancel any solve, clear the latched plan, check the route and start its solve."""
        header = self._route.header
        self._solver.cancel()
        self._plan, self._params = None, self.params()
        self._clear_outputs(header)
        try:
            route = path_to_route(self._route, self.get_parameter("frame_id").value)
        except InputError as exc:
            self._publish_status(header, "rejected", str(exc), DiagnosticStatus.ERROR)
            return
        self._solver.start(route, self._params)
        self._publish_status(header, "planning", "planning")
        self.get_logger().info(f"planning the route stamped {stamp_text(header.stamp)} "
                               f"({len(self._route.poses)} poses)")

    def _poll(self) -> None:
        if self._solver is None or not self._active:
            return
        outcome = self._solver.poll()
        if outcome is None:
            return
        header = self._route.header
        if outcome[0] == "error":
            self.get_logger().error(outcome[2])
            self._publish_status(header, outcome[1], outcome[2], DiagnosticStatus.ERROR)
            return
        self._plan = outcome[1]
        self._latency_ms = (time.monotonic() - self._since) * 1e3
        self._publish_plan(self._plan, self._latency_ms)

    def _publish_plan(self, plan: Plan, latency_ms: float) -> None:
        """Setpoints stamped now (their start), then the profile, markers and OK status."""
        header, frame = self._route.header, self.get_parameter("frame_id").value
        now = self.get_clock().now().to_msg()
        self._pubs["setpoints"].publish(plan_to_setpoints(
            plan, self.get_parameter("output_period").value, frame, now))
        self._pubs["profile"].publish(plan_to_speed_profile(plan, header, now))
        self._pubs["markers"].publish(plan_markers(plan, Header(frame_id=frame, stamp=now)))
        self._publish_status(header, "planned", "optimal", values={
            **plan_values(plan), "latency_ms": latency_ms, "setpoints_stamp": stamp_text(now)})
        s = plan.summary
        self.get_logger().info(f"planned {plan.grid.s[-1]:.0f} m: {s['travel_time_s']:.1f} s, "
                               f"{s['fuel_kg']:.3f} kg, solve {s['solve_time_s'] * 1e3:.0f} ms, "
                               f"latency {latency_ms:.0f} ms")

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
        elif self._active:
            self._publish_diagnostics(DiagnosticArray(status=[DiagnosticStatus(
                name=STATUS_NAME, hardware_id=NODE_NAME, level=DiagnosticStatus.OK,
                message="waiting for a route",
                values=[KeyValue(key="state", value="waiting")])]))


def main(args=None) -> None:
    run_node(PlannerNode, args)


if __name__ == "__main__":
    main()
