"""Declaring a node's parameters from its table (:mod:`rcerrt_ros.parameters`)."""

from __future__ import annotations

from typing import Any

from rcerrt_ros.parameters.table import coerce, NodeTable, ParameterSpec
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

#: The rclpy type of an array parameter declared without a value (an empty default).
_EMPTY_ARRAY_TYPES = {tuple[float, ...]: Parameter.Type.DOUBLE_ARRAY}


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of a table parameter: description, range, read-only."""
    result = ParameterDescriptor(description=spec.summary, read_only=spec.read_only)
    if spec.low is None and spec.high is None:
        return result
    if spec.value_type is int:
        low = int(spec.low) if spec.low is not None else -2 ** 63
        high = int(spec.high) if spec.high is not None else 2 ** 63 - 1
        result.integer_range = [IntegerRange(from_value=low, to_value=high)]
    elif spec.value_type is float:
        low = float(spec.low) if spec.low is not None else -float('inf')
        high = float(spec.high) if spec.high is not None else float('inf')
        result.floating_point_range = [FloatingPointRange(from_value=low, to_value=high)]
    else:
        raise TypeError(f'parameter {spec.name}: a range needs a number type')
    return result


def declare_table(node: Node, table: NodeTable) -> Any:
    """
    Declare every parameter of a node's table and return their start-up values as the table.

    An array parameter whose default is empty is declared by its type, without a value (rclpy
    cannot infer the type of an empty list); it reads as an empty tuple until it is set.

    Args:
        node: The node.
        table: The node's table.

    Returns:
        An instance of ``table.parameters`` with the values the node started with.

    Raises:
        rclpy.exceptions.ParameterException: an override outside the range or of the wrong type.
    """
    values = {}
    for spec in table.specs:
        if spec.value_type in _EMPTY_ARRAY_TYPES and not spec.default:
            node.declare_parameter(spec.name, _EMPTY_ARRAY_TYPES[spec.value_type],
                                   descriptor(spec))
        else:
            node.declare_parameter(spec.name, _ros_value(spec.default), descriptor(spec))
        values[spec.name] = read_parameter(node, spec)
    return table.parameters(**values)


def read_parameter(node: Node, spec: ParameterSpec) -> Any:
    """Return a declared parameter's value as the table's type (an unset array: empty)."""
    try:
        value = node.get_parameter(spec.name).value
    except ParameterUninitializedException:
        return ()
    return coerce(spec, value)


def _ros_value(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value
