"""Message conversion between numpy and sensor_msgs, cv_bridge style (numpy only, no rclpy).

Every helper either returns a valid message or value, or raises ConversionError naming what
is wrong with its input; none of them half-fills a message.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import CameraInfo, Image, JointState

RGB8 = 'rgb8'
RGB_CHANNELS = 3
PLUMB_BOB = 'plumb_bob'


class ConversionError(ValueError):
    """A message or array that cannot be converted, with the reason in its text."""


def stamp_from_seconds(seconds: float) -> Time:
    whole = math.floor(seconds)
    return Time(sec=int(whole), nanosec=min(int(round((seconds - whole) * 1e9)), 999_999_999))


def image_to_msg(rgb: np.ndarray, stamp: Time, frame_id: str) -> Image:
    """An HxWx3 uint8 array to an rgb8 Image."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8:
        raise ConversionError(f'expected a uint8 numpy array, got {getattr(rgb, "dtype", type(rgb))}')
    if rgb.ndim != 3 or rgb.shape[2] != RGB_CHANNELS:
        raise ConversionError(f'expected an HxWx3 array, got shape {rgb.shape}')
    height, width = rgb.shape[:2]
    msg = Image()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = height, width
    msg.encoding = RGB8
    msg.is_bigendian = 0
    msg.step = width * RGB_CHANNELS
    msg.data = np.ascontiguousarray(rgb).tobytes()
    return msg


def msg_to_image(msg: Image) -> np.ndarray:
    """An rgb8 Image to an HxWx3 uint8 array (a copy; rows padded by `step` are trimmed)."""
    if msg.encoding != RGB8:
        raise ConversionError(f'expected encoding {RGB8!r}, got {msg.encoding!r}')
    row = msg.width * RGB_CHANNELS
    if msg.step < row:
        raise ConversionError(f'step {msg.step} is shorter than a row of {row} bytes')
    if len(msg.data) != msg.step * msg.height:
        raise ConversionError(f'{len(msg.data)} data bytes, expected step x height = '
                              f'{msg.step} x {msg.height}')
    rows = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
    return rows[:, :row].reshape(msg.height, msg.width, RGB_CHANNELS).copy()


def camera_info_msg(intrinsics, stamp: Time, frame_id: str) -> CameraInfo:
    """CameraInfo for a distortion-free pinhole (icub_sim.camera.CameraIntrinsics)."""
    k = intrinsics
    msg = CameraInfo()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = k.width, k.height
    msg.distortion_model = PLUMB_BOB
    msg.d = [0.0] * 5
    msg.k = [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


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
