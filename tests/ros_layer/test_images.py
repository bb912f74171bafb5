"""icub_ros.images: the one Image/CameraInfo converter, its round trip and a clear error for every bad frame."""
import numpy as np
import pytest
from sensor_msgs.msg import Image

from icub_ros.images import ImageConversionError, camera_info_msg, image_msg, image_to_rgb, intrinsics_from_camera_info
from icub_ros.stamps import stamp_from_seconds, stamp_seconds
from icub_sim.camera import CameraIntrinsics


def rgb_frame(width=320, height=240):
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (height, width, 3), dtype=np.uint8)


def test_rgb8_round_trip():
    rgb = rgb_frame()
    msg = image_msg(rgb, stamp_from_seconds(12.5), 'eye')
    assert (msg.encoding, msg.width, msg.height, msg.step) == ('rgb8', 320, 240, 960)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (12, 500_000_000, 'eye')
    assert stamp_seconds(msg.header.stamp) == 12.5
    assert np.array_equal(image_to_rgb(msg, (320, 240)), rgb)


def test_bgr8_is_swapped_to_rgb():
    rgb = rgb_frame()
    msg = image_msg(np.ascontiguousarray(rgb[:, :, ::-1]))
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
    (dict(data=bytes(320 * 240 * 3 + 1)), 'bytes of data'),
    (dict(step=100), 'shorter than a row'),
])
def test_bad_frames_are_refused_with_the_reason(change, words):
    msg = image_msg(rgb_frame())
    for key, value in change.items():
        setattr(msg, key, value)
    with pytest.raises(ImageConversionError, match=words):
        image_to_rgb(msg, (320, 240))


@pytest.mark.parametrize('bad', [np.zeros((4, 4, 3), np.float32), np.zeros((4, 4, 2), np.uint8), [[1, 2, 3]]])
def test_image_msg_refuses_what_it_cannot_encode(bad):
    with pytest.raises(ImageConversionError, match='cannot encode'):
        image_msg(bad)


def test_mono8_is_encoded():
    msg = image_msg(np.zeros((4, 5), np.uint8))
    assert (msg.encoding, msg.width, msg.height, msg.step) == ('mono8', 5, 4, 5)


def test_camera_info_round_trip():
    k = CameraIntrinsics()
    msg = camera_info_msg(k, stamp_from_seconds(1.0), 'eye')
    assert (msg.width, msg.height) == (320, 240)
    np.testing.assert_allclose(np.reshape(msg.k, (3, 3)), k.matrix())
    assert list(msg.d) == [0.0] * 5
    assert msg.p[0] == k.fx and msg.p[2] == k.cx and msg.p[6] == k.cy
    np.testing.assert_allclose(intrinsics_from_camera_info(msg).matrix(), k.matrix())


@pytest.mark.parametrize('change, words', [
    (dict(width=0), 'no size'), (dict(k=[0.0] * 9), 'not a pinhole'),
    (dict(k=[float('nan')] + [0.0] * 8), 'not a pinhole'),
])
def test_unusable_camera_info_is_refused(change, words):
    msg = camera_info_msg(CameraIntrinsics())
    for key, value in change.items():
        setattr(msg, key, value)
    with pytest.raises(ImageConversionError, match=words):
        intrinsics_from_camera_info(msg)
