"""sensor_msgs/Image and CameraInfo <-> numpy, in the manner of cv_bridge (absent here).

One converter for every node and client. Each helper returns a valid message or array, or
raises ImageConversionError naming what is wrong; none half-fills a message.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import CameraInfo, Image

CHANNELS = {'rgb8': 3, 'bgr8': 3, 'mono8': 1}
PLUMB_BOB = 'plumb_bob'


class ImageConversionError(ValueError):
    """An image message or array that cannot be converted, with the reason in its text."""


def image_to_rgb(msg: Image, expected_size: tuple[int, int] | None = None) -> np.ndarray:
    """An HxWx3 uint8 RGB array (a view when possible) from an rgb8 or bgr8 Image.

    Rows padded beyond width x 3 bytes (`step`) are trimmed. expected_size is (width,
    height); a frame of another size is refused, since the camera model would not match it.
    """
    encoding = (msg.encoding or '').lower()
    if encoding not in ('rgb8', 'bgr8'):
        raise ImageConversionError(f'unsupported encoding {msg.encoding!r} (need rgb8 or bgr8)')
    width, height, step = int(msg.width), int(msg.height), int(msg.step)
    if width == 0 or height == 0 or len(msg.data) == 0:
        raise ImageConversionError(f'empty image ({width}x{height}, {len(msg.data)} bytes)')
    if expected_size is not None and (width, height) != tuple(expected_size):
        raise ImageConversionError(
            f'image is {width}x{height}, camera model expects {expected_size[0]}x{expected_size[1]}')
    row_bytes = width * 3
    if step < row_bytes:
        raise ImageConversionError(f'step {step} is shorter than a row of {row_bytes} bytes')
    if len(msg.data) != step * height:
        raise ImageConversionError(
            f'{len(msg.data)} bytes of data, expected step x height = {step} x {height}')
    pixels = _as_bytes(msg.data).reshape(height, step)[:, :row_bytes].reshape(height, width, 3)
    return pixels[:, :, ::-1] if encoding == 'bgr8' else pixels


def _as_bytes(data) -> np.ndarray:
    try:  # bytes, array.array('B'), memoryview: no copy
        return np.frombuffer(data, dtype=np.uint8)
    except TypeError:  # a plain list of ints
        return np.asarray(data, dtype=np.uint8)


def image_msg(array: np.ndarray, stamp=None, frame_id: str = '') -> Image:
    """An Image from an HxWx3 (rgb8) or HxW (mono8) uint8 array."""
    if not isinstance(array, np.ndarray) or array.dtype != np.uint8 or array.ndim not in (2, 3) or (
            array.ndim == 3 and array.shape[2] != 3):
        raise ImageConversionError(
            f'cannot encode {getattr(array, "dtype", type(array))} {getattr(array, "shape", "")}: '
            'need uint8 HxWx3 (rgb8) or HxW (mono8)')
    array = np.ascontiguousarray(array)
    msg = Image()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(array.shape[0]), int(array.shape[1])
    msg.encoding = 'rgb8' if array.ndim == 3 else 'mono8'
    msg.is_bigendian = 0
    msg.step = msg.width * (3 if array.ndim == 3 else 1)
    msg.data = array.tobytes()
    return msg


@dataclass(frozen=True)
class PinholeIntrinsics:
    """A distortion-free pinhole camera, as CameraInfo carries it."""
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def camera_info_msg(intrinsics, stamp=None, frame_id: str = '') -> CameraInfo:
    """CameraInfo for a distortion-free pinhole (anything with width, height, fx, fy, cx, cy)."""
    k = intrinsics
    msg = CameraInfo()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = int(k.width), int(k.height)
    msg.distortion_model = PLUMB_BOB
    msg.d = [0.0] * 5
    msg.k = [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def intrinsics_from_camera_info(msg: CameraInfo) -> PinholeIntrinsics:
    """The pinhole model of a CameraInfo; ImageConversionError for an unusable one."""
    k = [float(v) for v in msg.k]
    if msg.width == 0 or msg.height == 0:
        raise ImageConversionError(f'camera_info has no size ({msg.width}x{msg.height})')
    if len(k) != 9 or not all(math.isfinite(v) for v in k) or k[0] <= 0 or k[4] <= 0:
        raise ImageConversionError(f'camera_info K is not a pinhole matrix: {k}')
    return PinholeIntrinsics(int(msg.width), int(msg.height), k[0], k[4], k[2], k[5])
