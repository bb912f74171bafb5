"""Checking what users send the bridge, before anything in the world changes (no rclpy here).

A rejected command raises RobotCommandError with a sentence naming the problem; an accepted one
comes back with the warnings the node should log (a clamped position is executed, and said).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

# The joint rule is shared with the real robot's adapter, so it lives in a pure package.
from icub_sim.joint_commands import JointCommand, RobotCommandError, validate_joint_command

__all__ = ['JointCommand', 'ObjectCommand', 'RobotCommandError', 'parse_object_command', 'validate_joint_command']

NONE_WORD = 'NONE'


@dataclass(frozen=True)
class ObjectCommand:
    """Place `tool` (None clears the table) at (x, y) with `yaw`; None means the default spot."""
    tool: str | None
    x: float | None = None
    y: float | None = None
    yaw: float = 0.0


def parse_object_command(text: str, tool_names) -> ObjectCommand:
    """`KNIFE`, `KNIFE x y` or `KNIFE x y yaw` (metres, radians, root frame); `NONE` clears."""
    words = text.split()
    if not words:
        raise RobotCommandError('empty /sim/object command; send a tool name or NONE')
    name = words[0].upper()
    if name == NONE_WORD:
        if len(words) > 1:
            raise RobotCommandError(f'NONE takes no arguments, got {text!r}')
        return ObjectCommand(None)
    known = [t.upper() for t in tool_names]
    if name not in known:
        raise RobotCommandError(f'unknown tool {words[0]!r}; known tools: {", ".join(known)}, or NONE')
    if len(words) not in (1, 3, 4):
        raise RobotCommandError(f'expected "TOOL", "TOOL x y" or "TOOL x y yaw", got {text!r}')
    try:
        numbers = [float(w) for w in words[1:]]
    except ValueError:
        raise RobotCommandError(f'x, y and yaw must be numbers, got {text!r}') from None
    if not all(math.isfinite(v) for v in numbers):
        raise RobotCommandError(f'x, y and yaw must be finite, got {text!r}')
    if not numbers:
        return ObjectCommand(name)
    return ObjectCommand(name, numbers[0], numbers[1], numbers[2] if len(numbers) == 3 else 0.0)
