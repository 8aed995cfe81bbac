"""
Declare ROS parameters from :mod:`amphibious_planner.core.parameters` specs.

Every parameter gets its description, its range (rclpy rejects out-of-range sets by
itself) and read-only flag from the one schema the offline tools also use.
"""

from typing import Any, Dict, Iterable, List

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.parameters import ParamSpec


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Build the ParameterDescriptor of one spec."""
    d = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.kind == 'float' and spec.low is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
    elif spec.kind == 'int' and spec.low is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=1)]
    return d


def declare(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Declare every spec on ``node`` with its default and descriptor."""
    for spec in specs:
        if spec.kind == 'strings':
            # rclpy cannot tell the type of an empty list: declare the type instead
            node.declare_parameter(spec.name, list(spec.default) if spec.default
                                   else Parameter.Type.STRING_ARRAY, descriptor(spec))
        else:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))


def strings(node: Node, name: str) -> List[str]:
    """Return a string-array parameter's value ([] while it is declared but not set)."""
    try:
        return list(node.get_parameter(name).value or [])
    except ParameterUninitializedException:
        return []


def snapshot(node: Node, specs: Iterable[ParamSpec]) -> Dict[str, Any]:
    """Read the current values of ``specs`` as one {name: value} mapping."""
    return {s.name: strings(node, s.name) if s.kind == 'strings'
            else node.get_parameter(s.name).value for s in specs}
