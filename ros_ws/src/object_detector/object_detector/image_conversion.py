"""sensor_msgs/Image <-> numpy, in the manner of cv_bridge (which these machines lack).

Only what the detector needs: rgb8/bgr8 in, rgb8/mono8 out. Every refusal raises
ImageConversionError with a message that names the problem, so the node can log it and
drop the frame instead of dying.
"""
from __future__ import annotations

import numpy as np

CHANNELS = {'rgb8': 3, 'bgr8': 3, 'mono8': 1}


class ImageConversionError(ValueError):
    """An Image message that cannot be read as the image the detector expects."""


def image_to_rgb(msg, expected_size: tuple[int, int] | None = None) -> np.ndarray:
    """An HxWx3 uint8 RGB array (a view when possible) from an rgb8 or bgr8 Image message.

    expected_size is (width, height); a frame of another size is refused, since the
    camera model (intrinsics) would not match it.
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
    if len(msg.data) < step * height:
        raise ImageConversionError(
            f'{len(msg.data)} bytes of data, {step * height} needed for {height} rows of {step}')
    buffer = _as_bytes(msg.data)[:step * height]
    pixels = buffer.reshape(height, step)[:, :row_bytes].reshape(height, width, 3)
    if encoding == 'bgr8':
        pixels = pixels[:, :, ::-1]
    return pixels


def _as_bytes(data) -> np.ndarray:
    try:  # bytes, array.array('B'), memoryview: no copy
        return np.frombuffer(data, dtype=np.uint8)
    except TypeError:  # a plain list of ints
        return np.asarray(data, dtype=np.uint8)


def fill_image(msg, array: np.ndarray):
    """Fill an Image message from an HxWx3 (rgb8) or HxW (mono8) uint8 array; returns msg."""
    array = np.ascontiguousarray(array)
    if array.dtype != np.uint8 or array.ndim not in (2, 3) or (array.ndim == 3 and array.shape[2] != 3):
        raise ImageConversionError(f'cannot encode an array of {array.dtype} {array.shape}')
    msg.height, msg.width = int(array.shape[0]), int(array.shape[1])
    msg.encoding = 'rgb8' if array.ndim == 3 else 'mono8'
    msg.is_bigendian = 0
    msg.step = msg.width * (3 if array.ndim == 3 else 1)
    msg.data = array.tobytes()
    return msg
