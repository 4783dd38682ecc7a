"""Core parameters as ROS parameters: declared from the dataclass metadata, validated alike."""

from __future__ import annotations

import dataclasses
import math

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from ..errors import InputError
from ..params import SECTIONS, Params, check_consistency, check_value, field_meta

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


def declare_core_parameters(node: Node, sections=tuple(SECTIONS)) -> None:
    """Declare `section.key` for every field of the given sections, defaults from Params()."""
    defaults = Params()
    for section in sections:
        for f in dataclasses.fields(SECTIONS[section]):
            value = getattr(getattr(defaults, section), f.name)
            node.declare_parameter(f"{section}.{f.name}", NULL if value is None else value,
                                   descriptor(section, f.name))


def read_params(node: Node, sections=tuple(SECTIONS)) -> Params:
    """Params from the node's current values (undeclared sections keep their defaults)."""
    values = {s: {f.name: from_ros(node.get_parameter(f"{s}.{f.name}").value)
                  for f in dataclasses.fields(SECTIONS[s])} for s in sections}
    return Params(**{s: SECTIONS[s](**v) for s, v in values.items()})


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
