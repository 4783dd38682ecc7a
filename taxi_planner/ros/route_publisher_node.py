"""`route_publisher` lifecycle node: publishes a route file as a latched nav_msgs/Path in `map`.

Parameter `route`: `reference`, a .csv (x,y in m) or a .geojson (lon/lat), as for taxi-plan;
`arrive_by`: a deadline at the route's end, s after the route's stamp (the last pose's stamp;
the other poses' stamps are zero: no deadline).
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.lifecycle import (
    LifecycleNode,
    LifecyclePublisher,
    LifecycleState,
    TransitionCallbackReturn,
)
from std_msgs.msg import Header

from ..errors import InputError
from ..route.load import RouteInput, load_route
from .convert import LATCHED, add_seconds, route_to_path
from .parameters import AUTOSTART, NULL, declare_node_parameters, from_ros
from .runner import run_node


def route_message(route: RouteInput, frame_id: str, stamp: Time,
                  arrive_by: float | None = None) -> Path:
    """The route as a Path stamped `stamp`; every pose's stamp zero (no deadline) except the
    last one's, stamp + arrive_by seconds, when a deadline is given."""
    msg = route_to_path(route, frame_id, stamp)
    for pose in msg.poses:
        pose.header = Header(frame_id=frame_id)
    if arrive_by is not None:
        msg.poses[-1].header = Header(frame_id=frame_id, stamp=add_seconds(stamp, arrive_by))
    return msg


def check_arrive_by(value, name: str = "arrive_by") -> float | None:
    """None, or a positive finite number of seconds; InputError naming `name`."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0):
        raise InputError(f"{name} = {value!r} must be a positive number of seconds after the "
                         f"route's stamp, or null")
    return float(value)


class RoutePublisherNode(LifecycleNode):
    """Publishes one route, latched, each time it is activated (a lifecycle node).

    Subscribes: nothing. Publishes (a lifecycle publisher): `route` (nav_msgs/Path, reliable
    and transient-local, so a planner that starts later still gets it; the last pose stamped
    with the deadline). Parameters: `route` (reference, a .csv of x,y in m or a .geojson),
    `frame_id`, `arrive_by` (s after the route's stamp, 'null' for none) and `autostart`
    (configure and activate at start-up, read only).

    configure loads and checks the route, builds its message (stamped `stamp`, or now) and
    creates the lifecycle publisher; activate enables it (the base class) and publishes the
    message; deactivate disables it (DDS still hands the latched message to late joiners
    until cleanup destroys the publisher). With `autostart` (the default) the route is
    published at construction, as by a plain node, and a bad route raises InputError there.
    """

    def __init__(self, route: str | None = None, stamp: Time | None = None,
                 arrive_by: float | None = None, **kwargs):
        """`stamp`: the route's stamp (default: now on this node's clock, at configure)."""
        super().__init__("route_publisher", **kwargs)
        self.declare_parameter("route", route or "reference", ParameterDescriptor(
            description="reference, a .csv (x,y in m) or a .geojson LineString (lon/lat)"))
        self.declare_parameter("frame_id", "map", ParameterDescriptor(
            description="frame_id of the published Path"))
        self.declare_parameter("arrive_by", NULL if arrive_by is None else arrive_by,
                               ParameterDescriptor(
                                   description="deadline at the route's end [s after the "
                                   "route's stamp]; 'null' for none", dynamic_typing=True))
        declare_node_parameters(self, {"autostart": AUTOSTART})
        self._stamp = stamp
        self._route: RouteInput | None = None  # from configure to cleanup
        self._deadline: float | None = None  # s after the stamp, None for none
        self._message: Path | None = None
        self._publisher: LifecyclePublisher | None = None
        self._configure_error = ""
        if self.get_parameter("autostart").value:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                raise InputError(self._configure_error)  # the caller reports it
            self.trigger_activate()

    # lifecycle ---------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load and check the route, build its message, create the publisher. A bad route
        fails the transition quietly (autostart raises InputError; the caller reports it)."""
        try:
            deadline = check_arrive_by(from_ros(self.get_parameter("arrive_by").value))
            route = load_route(self.get_parameter("route").value)
        except InputError as exc:
            self._configure_error = str(exc)
            return TransitionCallbackReturn.FAILURE
        self._route, self._deadline = route, deadline
        self._message = route_message(route, self.get_parameter("frame_id").value,
                                      self._stamp or self.get_clock().now().to_msg(), deadline)
        self._publisher = self.create_lifecycle_publisher(Path, "route", LATCHED)
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable the publisher (the base class), then publish the route."""
        result = super().on_activate(state)
        self.publisher.publish(self.message)
        when = "" if self._deadline is None else f", arrive by +{self._deadline:g} s"
        self.get_logger().info(f"published route {self.get_parameter('route').value} "
                               f"({self.route.x.size} poses{when})")
        return result

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release()
        return super().on_shutdown(state)

    def _release(self) -> None:
        """Destroy the publisher and forget the route."""
        if self._publisher is not None:
            self.destroy_lifecycle_publisher(self._publisher)
        self._publisher, self._message, self._route = None, None, None

    # what exists from configure to cleanup
    @property
    def route(self) -> RouteInput:
        """The loaded route."""
        assert self._route is not None, "the route exists from configure to cleanup"
        return self._route

    @property
    def message(self) -> Path:
        """The route's message, as published."""
        assert self._message is not None, "the message exists from configure to cleanup"
        return self._message

    @property
    def publisher(self) -> LifecyclePublisher:
        """The `route` lifecycle publisher."""
        assert self._publisher is not None, "the publisher exists from configure to cleanup"
        return self._publisher


def main(args=None) -> None:
    run_node(RoutePublisherNode, args)


if __name__ == "__main__":
    main()
