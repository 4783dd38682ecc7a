"""The planner node's outputs: its lifecycle publishers and what it sends on them.

`setpoints` (trajectory_msgs/JointTrajectory), `speed_profile` (nav_msgs/Path), `plan_markers`
(visualization_msgs/MarkerArray) and `plan_status` (diagnostic_msgs/DiagnosticArray) are
latched; `/diagnostics` repeats the status. Lifecycle publishers: the node's activate and
deactivate (the base class) enable and disable them.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Path
from rclpy.lifecycle import LifecycleNode
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from ..params import NODE_NAME
from ..plan import Plan
from .convert import (
    LATCHED,
    STATUS_NAME,
    VOLATILE,
    empty_setpoints,
    plan_markers,
    plan_status,
    plan_to_setpoints,
    plan_to_speed_profile,
)

# the level of each status state; any other state (rejected, infeasible, failed, internal)
# is an error
LEVEL = {"planning": DiagnosticStatus.OK, "planned": DiagnosticStatus.OK,
         "replanning": DiagnosticStatus.OK, "replanned": DiagnosticStatus.OK,
         "superseded": DiagnosticStatus.WARN, "inactive": DiagnosticStatus.WARN}


class PlanOutputs:
    """The planner's lifecycle publishers (made by its configure, destroyed by destroy) and
    the latest status, which /diagnostics repeats."""

    def __init__(self, node: LifecycleNode) -> None:
        self._node = node
        self.publishers = {
            "setpoints": node.create_lifecycle_publisher(JointTrajectory, "setpoints", LATCHED),
            "profile": node.create_lifecycle_publisher(Path, "speed_profile", LATCHED),
            "status": node.create_lifecycle_publisher(DiagnosticArray, "plan_status", LATCHED),
            "markers": node.create_lifecycle_publisher(MarkerArray, "plan_markers", LATCHED),
            "diagnostics": node.create_lifecycle_publisher(DiagnosticArray, "/diagnostics",
                                                           VOLATILE),
        }
        self.status: DiagnosticArray | None = None

    def destroy(self) -> None:
        for pub in self.publishers.values():
            self._node.destroy_lifecycle_publisher(pub)
        self.publishers = {}

    def plan(self, plan: Plan, header: Header, frame: str, period: float, now: Time) -> None:
        """Setpoints every period (s) stamped now (the plan's t = 0), the speed profile of the
        route's header, and the markers."""
        self.publishers["setpoints"].publish(plan_to_setpoints(plan, period, frame, now))
        self.publishers["profile"].publish(plan_to_speed_profile(plan, header, now))
        self.publishers["markers"].publish(plan_markers(plan, Header(frame_id=frame,
                                                                     stamp=now)))

    def clear(self, header: Header, frame: str, now: Time) -> None:
        """Empty setpoints, profile and markers: a plan for another route never stays
        latched."""
        self.publishers["setpoints"].publish(empty_setpoints(frame, now))
        self.publishers["profile"].publish(plan_to_speed_profile(None, header, now))
        self.publishers["markers"].publish(plan_markers(None, Header(frame_id=frame, stamp=now)))

    def publish_status(self, header: Header, state: str, message: str,
                       level: int | None = None, values: dict | None = None) -> None:
        """The plan_status of a state (at its LEVEL unless level is given), kept and sent to
        /diagnostics too."""
        msg = plan_status(header, state, LEVEL.get(state, DiagnosticStatus.ERROR)
                          if level is None else level, message, values)
        self.publishers["status"].publish(msg)
        self.status = msg
        self.diagnostics(msg)

    def diagnostics(self, msg: DiagnosticArray) -> None:
        """msg's statuses on /diagnostics, stamped now (nothing once destroyed)."""
        pub = self.publishers.get("diagnostics")
        if pub is not None:
            pub.publish(DiagnosticArray(
                header=Header(stamp=self._node.get_clock().now().to_msg()), status=msg.status))

    def error(self, what: str, text: str) -> None:
        """An ERROR about `what` (not a plan status) on /diagnostics."""
        self.diagnostics(DiagnosticArray(status=[DiagnosticStatus(
            name=f"{NODE_NAME}: {what}", hardware_id=NODE_NAME, level=DiagnosticStatus.ERROR,
            message=text)]))

    def repeat_diagnostics(self) -> None:
        """The latest status again on /diagnostics, or "waiting for a route"."""
        if self.status is not None:
            self.diagnostics(self.status)
            return
        self.diagnostics(DiagnosticArray(status=[DiagnosticStatus(
            name=STATUS_NAME, hardware_id=NODE_NAME, level=DiagnosticStatus.OK,
            message="waiting for a route", values=[KeyValue(key="state", value="waiting")])]))
