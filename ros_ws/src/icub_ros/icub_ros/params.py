"""Node parameters with descriptors, declared one way in every node.

Each parameter carries a description (what `ros2 param describe` shows) and, for numbers, a
range. A parameter the node reads only at start is read-only, so `ros2 param set` is refused
with rclpy's own reason instead of being accepted and ignored.
"""
from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


def declare(node: Node, name: str, default, description: str, *, minimum=None, maximum=None,
            read_only: bool = True):
    """Declare `name` with `default` and return its value (an override from YAML or -p wins)."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if minimum is not None or maximum is not None:
        if isinstance(default, bool):
            raise TypeError(f'{name}: a range on a bool parameter')
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(
                from_value=int(minimum if minimum is not None else -2**31),
                to_value=int(maximum if maximum is not None else 2**31 - 1), step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(minimum if minimum is not None else -1e300),
                to_value=float(maximum if maximum is not None else 1e300), step=0.0)]
    return node.declare_parameter(name, default, descriptor).value
