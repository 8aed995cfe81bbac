"""
Declare ROS parameters from :mod:`amphibious_planner.core.parameters` specs.

Every parameter gets its description, its range (rclpy rejects out-of-range sets by
itself) and read-only flag from the one schema the offline tools also use.
"""

from typing import Any, Dict, Iterable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node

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
        node.declare_parameter(spec.name, spec.default, descriptor(spec))


def snapshot(node: Node, specs: Iterable[ParamSpec]) -> Dict[str, Any]:
    """Read the current values of ``specs`` as one {name: value} mapping."""
    names = [s.name for s in specs]
    return {n: p.value for n, p in zip(names, node.get_parameters(names))}
