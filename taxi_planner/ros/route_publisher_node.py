"""`route_publisher` node: publishes a route file as a latched nav_msgs/Path in `map`.

Parameter `route`: `reference`, a .csv (x,y in m) or a .geojson (lon/lat), as for taxi-plan;
`arrive_by`: a deadline at the route's end, s after the route's stamp (the last pose's stamp;
the other poses' stamps are zero: no deadline).
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from std_msgs.msg import Header

from ..errors import InputError
from ..route.load import RouteInput, load_route
from .convert import LATCHED, add_seconds, route_to_path
from .parameters import NULL, from_ros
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


class RoutePublisherNode(Node):
    """Publishes one route, once, at construction (a plain node, not a lifecycle node).

    Subscribes: nothing. Publishes: `route` (nav_msgs/Path, reliable and transient-local, so
    a planner that starts later still gets it; the last pose stamped with the deadline).
    Parameters: `route` (reference, a .csv of x,y in m or a .geojson), `frame_id` and
    `arrive_by` (s after the route's stamp, 'null' for none).

    Not a lifecycle node: it has no timer and nothing to configure or serve; its one message
    is latched by DDS. A lifecycle publisher would drop that message until a manager (which
    the launch file does not run) activated the node.
    """

    def __init__(self, route: str | None = None, stamp: Time | None = None,
                 arrive_by: float | None = None, **kwargs):
        """`stamp`: the route's stamp (default: now on this node's clock)."""
        super().__init__("route_publisher", **kwargs)
        self.declare_parameter("route", route or "reference", ParameterDescriptor(
            description="reference, a .csv (x,y in m) or a .geojson LineString (lon/lat)"))
        self.declare_parameter("frame_id", "map", ParameterDescriptor(
            description="frame_id of the published Path"))
        self.declare_parameter("arrive_by", NULL if arrive_by is None else arrive_by,
                               ParameterDescriptor(
                                   description="deadline at the route's end [s after the "
                                   "route's stamp]; 'null' for none", dynamic_typing=True))
        self.publisher = self.create_publisher(Path, "route", LATCHED)
        spec = self.get_parameter("route").value
        deadline = check_arrive_by(from_ros(self.get_parameter("arrive_by").value))
        self.route = load_route(spec)  # InputError for a bad file: the caller reports it
        self.message = route_message(self.route, self.get_parameter("frame_id").value,
                                     stamp or self.get_clock().now().to_msg(), deadline)
        self.publisher.publish(self.message)
        when = "" if deadline is None else f", arrive by +{deadline:g} s"
        self.get_logger().info(f"published route {spec} ({self.route.x.size} poses{when})")


def main(args=None) -> None:
    run_node(RoutePublisherNode, args)


if __name__ == "__main__":
    main()
