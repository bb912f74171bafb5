"""Checking what users send the bridge, before anything in the world changes (no rclpy here).

A rejected command raises RobotCommandError with a sentence naming the problem; an accepted one
comes back with the warnings the node should log (a clamped position is executed, and said).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

NONE_WORD = 'NONE'


class RobotCommandError(ValueError):
    """A command the bridge will not execute; the text says why."""


@dataclass(frozen=True)
class JointCommand:
    targets: dict[str, float]
    warnings: tuple[str, ...] = field(default_factory=tuple)


@dataclass(frozen=True)
class ObjectCommand:
    """Place `tool` (None clears the table) at (x, y) with `yaw`; None means the default spot."""
    tool: str | None
    x: float | None = None
    y: float | None = None
    yaw: float = 0.0


def validate_joint_command(names, positions, limits: dict[str, tuple[float, float]],
                           group: str) -> JointCommand:
    """Targets by name for the joints of `group` (whose limits are given), clamped into them."""
    if not names:
        raise RobotCommandError(f'{group} command is empty')
    if len(names) != len(positions):
        raise RobotCommandError(f'{group} command has {len(names)} names but {len(positions)} positions')
    unknown = [n for n in names if n not in limits]
    if unknown:
        raise RobotCommandError(f'{group} command names unknown joint(s) {", ".join(map(repr, unknown))}; '
                           f'{group} joints are {", ".join(limits)}')
    repeated = sorted({n for n in names if list(names).count(n) > 1})
    if repeated:
        raise RobotCommandError(f'{group} command names joint(s) more than once: {", ".join(repeated)}')
    bad = [f'{n}={p}' for n, p in zip(names, positions) if not math.isfinite(p)]
    if bad:
        raise RobotCommandError(f'{group} command has non-finite position(s): {", ".join(bad)}')
    targets, warnings = {}, []
    for name, position in zip(names, positions):
        lower, upper = limits[name]
        clamped = min(max(position, lower), upper)
        if clamped != position:
            warnings.append(f'{name}: {position:.4f} rad is outside [{lower:.4f}, {upper:.4f}], '
                            f'clamped to {clamped:.4f}')
        targets[name] = clamped
    return JointCommand(targets, tuple(warnings))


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
