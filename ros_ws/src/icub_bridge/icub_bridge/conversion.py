"""JointState conversion for the bridge (no rclpy); images go through icub_ros.images.

Every helper either returns a valid message or value, or raises ConversionError naming what
is wrong with its input; none of them half-fills a message.
"""
from __future__ import annotations

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState


class ConversionError(ValueError):
    """A message or array that cannot be converted, with the reason in its text."""


def joint_state_msg(names, positions, velocities, stamp: Time) -> JointState:
    if not (len(names) == len(positions) == len(velocities)):
        raise ConversionError(f'{len(names)} names, {len(positions)} positions and '
                              f'{len(velocities)} velocities')
    msg = JointState()
    msg.header.stamp = stamp
    msg.name = list(names)
    msg.position = [float(p) for p in positions]
    msg.velocity = [float(v) for v in velocities]
    return msg


def joint_command_from_msg(msg: JointState) -> tuple[list[str], list[float]]:
    """The (names, positions) of a command; velocity and effort are ignored."""
    names, positions = list(msg.name), [float(p) for p in msg.position]
    if not names and not positions:
        raise ConversionError('empty command: no joint names and no positions')
    if len(names) != len(positions):
        raise ConversionError(f'{len(names)} joint names but {len(positions)} positions')
    return names, positions
