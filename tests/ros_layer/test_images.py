"""Image message <-> numpy conversion: the round trip, and a clear error for every bad frame."""
import numpy as np
import pytest
from sensor_msgs.msg import Image

from object_detector.image_conversion import ImageConversionError, fill_image, image_to_rgb


def rgb_frame(width=320, height=240):
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (height, width, 3), dtype=np.uint8)


def test_rgb8_round_trip():
    rgb = rgb_frame()
    msg = fill_image(Image(), rgb)
    assert (msg.encoding, msg.width, msg.height, msg.step) == ('rgb8', 320, 240, 960)
    assert np.array_equal(image_to_rgb(msg, (320, 240)), rgb)


def test_bgr8_is_swapped_to_rgb():
    rgb = rgb_frame()
    msg = fill_image(Image(), np.ascontiguousarray(rgb[:, :, ::-1]))
    msg.encoding = 'bgr8'
    assert np.array_equal(image_to_rgb(msg), rgb)


def test_row_padding_is_skipped():
    rgb = rgb_frame(5, 4)
    padded = np.zeros((4, 16), np.uint8)
    padded[:, :15] = rgb.reshape(4, 15)
    msg = Image(width=5, height=4, encoding='rgb8', step=16, data=padded.tobytes())
    assert np.array_equal(image_to_rgb(msg), rgb)


@pytest.mark.parametrize('change, words', [
    (dict(encoding='mono16'), 'unsupported encoding'),
    (dict(width=0, height=0, step=0, data=b''), 'empty image'),
    (dict(width=160, height=120, step=480, data=bytes(160 * 120 * 3)), 'expects 320x240'),
    (dict(data=bytes(100)), 'bytes of data'),
    (dict(step=100), 'shorter than a row'),
])
def test_bad_frames_are_refused_with_the_reason(change, words):
    msg = fill_image(Image(), rgb_frame())
    for key, value in change.items():
        setattr(msg, key, value)
    with pytest.raises(ImageConversionError, match=words):
        image_to_rgb(msg, (320, 240))


def test_fill_image_refuses_non_uint8():
    with pytest.raises(ImageConversionError, match='cannot encode'):
        fill_image(Image(), np.zeros((4, 4, 3), np.float32))
