"""
Declare ROS parameters from :mod:`amphibious_planner.core.parameters` specs.

Every parameter gets its description, its range (rclpy rejects out-of-range sets by
itself) and read-only flag from the one schema the offline tools also use.

A double parameter takes an integer too, as users type it (``k_att: 20`` in a YAML file,
``ros2 param set /planner apf.k_att 20``): the integer is converted to a double, then
range-checked as one.  rclpy alone rejects it ("expected DOUBLE got INTEGER") and a YAML
file with it stops the node at start-up.
"""

from typing import Any, Dict, Iterable, List

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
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
    """
    Declare every spec on ``node`` with its default and descriptor.

    An integer override of a double parameter (from a YAML file or ``-p``) is taken as
    that double; every later set of one is converted the same way (a pre-set callback).
    """
    specs = list(specs)
    for spec in specs:
        if spec.kind == 'strings':
            # rclpy cannot tell the type of an empty list: declare the type instead
            node.declare_parameter(spec.name, list(spec.default) if spec.default
                                   else Parameter.Type.STRING_ARRAY, descriptor(spec))
        elif spec.kind == 'float':
            _declare_double(node, spec)
        else:
            node.declare_parameter(spec.name, spec.default, descriptor(spec))
    doubles = {s.name for s in specs if s.kind == 'float'}
    if doubles:
        node.add_pre_set_parameters_callback(lambda params: integers_as_doubles(params,
                                                                                doubles))


def _declare_double(node: Node, spec: ParamSpec) -> None:
    try:
        node.declare_parameter(spec.name, float(spec.default), descriptor(spec))
        return
    except InvalidParameterTypeException:
        pass
    # the override is not a double: read it through a dynamically typed declaration
    value = node.declare_parameter(spec.name, float(spec.default),
                                   ParameterDescriptor(dynamic_typing=True)).value
    node.undeclare_parameter(spec.name)
    if not isinstance(value, int) or isinstance(value, bool):
        raise InvalidParameterTypeException(Parameter(spec.name, value=value), 'DOUBLE')
    # declared with its default, then set to the integer as a double: range-checked like
    # any set
    node.declare_parameter(spec.name, float(spec.default), descriptor(spec),
                           ignore_override=True)
    result = node.set_parameters([Parameter(spec.name, Parameter.Type.DOUBLE,
                                            float(value))])[0]
    if not result.successful:
        raise InvalidParameterValueException(spec.name, value, result.reason)


def integers_as_doubles(params: List[Parameter], doubles) -> List[Parameter]:
    """Return ``params`` with every integer for a name in ``doubles`` made a double."""
    return [Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
            if p.name in doubles and p.type_ == Parameter.Type.INTEGER else p
            for p in params]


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
