"""Core parameters as ROS parameters: declared from the dataclass metadata, validated alike."""

from __future__ import annotations

import dataclasses
import math

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..errors import InputError
from ..params import SECTIONS, Params, check_consistency, check_value, field_meta, params_from_dict

NULL = "null"  # rcl's params-file parser reads YAML null as this string


def descriptor(section: str, key: str) -> ParameterDescriptor:
    meta = field_meta(section, key)
    text = f"{meta['doc']} [{meta['unit']}] ({meta['source']})"
    if meta["nullable"]:
        return ParameterDescriptor(description=text + "; 'null' for none", dynamic_typing=True)
    desc = ParameterDescriptor(description=text)
    if meta["lo"] is not None and math.isfinite(meta["hi"]):
        desc.floating_point_range = [FloatingPointRange(from_value=float(meta["lo"]),
                                                        to_value=float(meta["hi"]))]
    return desc


def from_ros(value):
    return None if value == NULL else value


def _is_double(section: str, key: str) -> bool:
    default = getattr(getattr(Params(), section), key)
    return isinstance(default, float) or field_meta(section, key)["nullable"]


def _as_double(p: Parameter, sections) -> Parameter:
    """An integer given for a double core parameter, as that double (70000 -> 70000.0)."""
    section, _, key = p.name.partition(".")
    if (section in sections and p.type_ == Parameter.Type.INTEGER
            and key in {f.name for f in dataclasses.fields(SECTIONS[section])}
            and _is_double(section, key)):
        return Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
    return p


def declare_core_parameters(node: Node, sections=tuple(SECTIONS),
                            defaults: dict | None = None) -> None:
    """Declare `section.key` for every field of the given sections, defaults from Params()
    unless `defaults` names the key. Integers given for doubles (overrides and later sets)
    are taken as doubles."""
    base, defaults = Params(), defaults or {}
    overrides = node._parameter_overrides  # rclpy has no public hook before declaration
    for name, p in list(overrides.items()):
        overrides[name] = _as_double(p, sections)
    node.add_pre_set_parameters_callback(lambda ps: [_as_double(p, sections) for p in ps])
    for section in sections:
        for f in dataclasses.fields(SECTIONS[section]):
            name = f"{section}.{f.name}"
            value = defaults.get(name, getattr(getattr(base, section), f.name))
            node.declare_parameter(name, NULL if value is None else value,
                                   descriptor(section, f.name))


def read_params(node: Node, sections=tuple(SECTIONS)) -> Params:
    """Params from the node's current values (undeclared sections keep their defaults)."""
    values = {s: {f.name: from_ros(node.get_parameter(f"{s}.{f.name}").value)
                  for f in dataclasses.fields(SECTIONS[s])} for s in sections}
    return Params(**{s: SECTIONS[s](**v) for s, v in values.items()})


def check_params(node: Node, sections=tuple(SECTIONS)) -> Params:
    """The node's core parameters, each checked as the YAML loader checks it (InputError)."""
    return params_from_dict(read_params(node, sections).to_dict())


def validate_changes(node: Node, changes, sections=tuple(SECTIONS)) -> SetParametersResult:
    """Reject impossible values with the reason; other (node-own) parameters pass through."""
    current = read_params(node, sections).to_dict()
    try:
        for p in changes:
            section, _, key = p.name.partition(".")
            if section not in sections:
                continue
            value = from_ros(p.value)
            if isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            check_value(section, key, value)
            current[section][key] = value
        check_consistency(Params(**{s: SECTIONS[s](**v) for s, v in current.items()}))
    except (InputError, ValueError, TypeError) as exc:
        return SetParametersResult(successful=False, reason=str(exc))
    return SetParametersResult(successful=True)


@dataclasses.dataclass(frozen=True)
class NodeParameter:
    """One of a node's own parameters (not a core one): its default, a description with the
    unit in brackets, the range of a number (from, to), and whether it is read only."""

    default: object
    description: str
    limits: tuple[float, float] | None = None
    read_only: bool = False


def declare_node_parameters(node: Node, table: dict[str, NodeParameter]) -> None:
    """Declares the node's own parameters of table (name -> NodeParameter)."""
    for name, spec in table.items():
        ranges = [] if spec.limits is None else [
            FloatingPointRange(from_value=spec.limits[0], to_value=spec.limits[1])]
        node.declare_parameter(name, spec.default, ParameterDescriptor(
            description=spec.description, floating_point_range=ranges,
            read_only=spec.read_only))


# every node's: configure and activate at start-up (no lifecycle manager needed)
AUTOSTART = NodeParameter(True, "configure and activate at start-up", read_only=True)
# the planner node's own parameters (besides the core's)
PLANNER_PARAMETERS = {
    "output_period": NodeParameter(0.5, "setpoint time step [s]", (0.01, 10.0)),
    "frame_id": NodeParameter("map", "frame the route must be given in (not empty)"),
    "route_durability": NodeParameter(
        "transient_local", "route subscription durability: transient_local (latched routes; "
        "volatile publishers do not match) or volatile (any publisher, no late join)",
        read_only=True),
    "autostart": AUTOSTART,
    "start_s": NodeParameter(0.0, "plan each route from this arc length [m] (at "
                             "planner.start_speed)", (0.0, 1e6)),
    "replan_period": NodeParameter(1.0, "how often the odometry is checked against the plan "
                                   "[s]; 0 = never replan", (0.0, 60.0)),
    "replan_time_tolerance": NodeParameter(2.0, "replan when the predicted arrival misses the "
                                           "last deadline by more [s]", (0.01, 600.0)),
    "replan_distance_tolerance": NodeParameter(5.0, "replan when the aircraft is farther "
                                               "along-track from the plan [m]", (0.01, 1000.0)),
}
