"""`planner` node (name taxi_planner): route in, setpoints, speed profile and status out.

Every core parameter is a ROS parameter (`aircraft.mass`, ...), plus `output_period` and
`frame_id`. Solving runs on a worker thread; a route that arrives during a solve supersedes
it and only the newest route's plan is published.
"""

from __future__ import annotations

import threading

from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from ..errors import InfeasibleError, InputError, VerificationError
from ..params import NODE_NAME, Params
from ..plan import plan_route
from .convert import LATCHED, path_to_route, plan_status, plan_to_setpoints, plan_to_speed_profile
from .parameters import declare_core_parameters, read_params, validate_changes
from .runner import run_node


class PlannerNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        declare_core_parameters(self)
        self.declare_parameter("output_period", 0.5, ParameterDescriptor(
            description="setpoint time step [s]",
            floating_point_range=[FloatingPointRange(from_value=0.01, to_value=10.0)]))
        self.declare_parameter("frame_id", "map", ParameterDescriptor(
            description="frame the route must be given in"))
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(lambda _: self._wake())
        self.pub_setpoints = self.create_publisher(JointTrajectory, "setpoints", LATCHED)
        self.pub_profile = self.create_publisher(Path, "speed_profile", LATCHED)
        self.pub_status = self.create_publisher(DiagnosticArray, "plan_status", LATCHED)
        self.create_subscription(Path, "route", self._on_route, LATCHED)
        self._lock = threading.Condition()
        self._route_msg: Path | None = None
        self._generation = 0
        self._closing = False
        self._worker = threading.Thread(target=self._work, daemon=True)
        self._worker.start()
        self.get_logger().info(
            f"ready: waiting for routes (frame {self.get_parameter('frame_id').value}, "
            f"output_period {self.get_parameter('output_period').value} s)")

    def params(self) -> Params:
        return read_params(self)

    def _validate(self, changes) -> SetParametersResult:
        return validate_changes(self, changes)

    def _on_route(self, msg: Path) -> None:
        with self._lock:
            self._route_msg = msg
        self._wake()

    def _wake(self) -> None:
        with self._lock:
            self._generation += 1
            self._lock.notify()

    def _work(self) -> None:
        seen = 0
        while True:
            with self._lock:
                while not self._closing and (self._generation == seen or self._route_msg is None):
                    self._lock.wait()
                if self._closing:
                    return
                seen, msg = self._generation, self._route_msg
            self._plan_and_publish(msg, seen)

    def _is_latest(self, generation: int) -> bool:
        with self._lock:
            return generation == self._generation

    def _plan_and_publish(self, msg: Path, generation: int) -> None:
        stamp = self.get_clock().now().to_msg()
        try:
            frame = self.get_parameter("frame_id").value
            plan = plan_route(path_to_route(msg, frame), self.params())
        except (InputError, InfeasibleError, VerificationError) as exc:
            reason = str(exc)
        except Exception as exc:  # noqa: BLE001 - a node must never die on its input
            reason = f"internal error on this route: {type(exc).__name__}: {exc}"
        else:
            reason = None
        if reason is not None:
            if self._is_latest(generation):
                self.get_logger().error(reason)
                self.pub_status.publish(plan_status(stamp, error=reason))
            return
        if not self._is_latest(generation):
            return
        period = self.get_parameter("output_period").value
        self.pub_setpoints.publish(plan_to_setpoints(plan, period, frame, stamp))
        self.pub_profile.publish(plan_to_speed_profile(plan, frame, stamp))
        self.pub_status.publish(plan_status(stamp, plan))
        s = plan.summary
        self.get_logger().info(f"planned {plan.grid.s[-1]:.0f} m: {s['travel_time_s']:.1f} s, "
                               f"{s['fuel_kg']:.3f} kg, solve {s['solve_time_s'] * 1e3:.0f} ms")

    def destroy_node(self):
        with self._lock:
            self._closing = True
            self._lock.notify()
        self._worker.join(timeout=5.0)
        return super().destroy_node()


def main(args=None) -> None:
    run_node(PlannerNode, args)


if __name__ == "__main__":
    main()
