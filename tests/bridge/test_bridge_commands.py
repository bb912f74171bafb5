"""Checking bridge commands and converting messages, without a ROS graph."""
import math

import numpy as np
import pytest
from sensor_msgs.msg import Image, JointState

from icub_bridge.commands import CommandError, parse_object_command, validate_joint_command
from icub_bridge.conversion import (ConversionError, camera_info_msg, image_to_msg,
                                    joint_command_from_msg, joint_state_msg, msg_to_image,
                                    stamp_from_seconds)
from icub_sim.camera import CameraIntrinsics

LIMITS = {'neck_pitch': (-0.7, 0.38), 'neck_roll': (-0.35, 0.35), 'neck_yaw': (-0.87, 0.87)}
TOOLS = ('KNIFE', 'SAW', 'HAMMER')


def test_valid_joint_command_passes_unchanged():
    command = validate_joint_command(['neck_yaw', 'neck_pitch'], [0.2, -0.1], LIMITS, 'head')
    assert command.targets == {'neck_yaw': 0.2, 'neck_pitch': -0.1}
    assert command.warnings == ()


def test_out_of_limit_positions_are_clamped_and_warned():
    command = validate_joint_command(['neck_yaw', 'neck_roll'], [2.0, -1.0], LIMITS, 'head')
    assert command.targets == {'neck_yaw': 0.87, 'neck_roll': -0.35}
    assert len(command.warnings) == 2 and 'neck_yaw' in command.warnings[0]
    assert 'clamped' in command.warnings[0]


@pytest.mark.parametrize('names, positions, reason', [
    ([], [], 'empty'),
    (['neck_yaw'], [0.1, 0.2], '1 names but 2 positions'),
    (['neck_yaw', 'r_elbow'], [0.1, 0.2], "unknown joint\\(s\\) 'r_elbow'"),
    (['neck_yaw'], [math.nan], 'non-finite'),
    (['neck_yaw'], [math.inf], 'non-finite'),
    (['neck_yaw', 'neck_yaw'], [0.1, 0.2], 'more than once'),
])
def test_bad_joint_commands_are_rejected_with_the_reason(names, positions, reason):
    with pytest.raises(CommandError, match=reason):
        validate_joint_command(names, positions, LIMITS, 'head')


@pytest.mark.parametrize('text, expected', [
    ('KNIFE', ('KNIFE', None, None, 0.0)),
    ('knife', ('KNIFE', None, None, 0.0)),
    ('SAW -0.3 0.1', ('SAW', -0.3, 0.1, 0.0)),
    ('  HAMMER -0.3 0.1 1.57 ', ('HAMMER', -0.3, 0.1, 1.57)),
    ('NONE', (None, None, None, 0.0)),
    ('none', (None, None, None, 0.0)),
])
def test_object_commands(text, expected):
    command = parse_object_command(text, TOOLS)
    assert (command.tool, command.x, command.y, command.yaw) == expected


@pytest.mark.parametrize('text, reason', [
    ('', 'empty'),
    ('SPOON', "unknown tool 'SPOON'"),
    ('KNIFE 0.1', 'TOOL x y'),
    ('KNIFE 0.1 0.2 0.3 0.4', 'TOOL x y'),
    ('KNIFE a b', 'numbers'),
    ('KNIFE nan 0.1', 'finite'),
    ('NONE 1', 'no arguments'),
])
def test_malformed_object_commands_are_rejected(text, reason):
    with pytest.raises(CommandError, match=reason):
        parse_object_command(text, TOOLS)


def test_image_round_trip():
    rgb = np.random.default_rng(0).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    msg = image_to_msg(rgb, stamp_from_seconds(12.5), 'eye')
    assert (msg.width, msg.height, msg.encoding, msg.step) == (320, 240, 'rgb8', 960)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 500_000_000)
    np.testing.assert_array_equal(msg_to_image(msg), rgb)


def test_padded_rows_are_trimmed():
    msg = Image(height=2, width=2, encoding='rgb8', step=8, data=bytes(range(16)))
    image = msg_to_image(msg)
    assert image.shape == (2, 2, 3)
    assert image[1, 0].tolist() == [8, 9, 10]


@pytest.mark.parametrize('bad, reason', [
    (np.zeros((4, 4), np.uint8), 'HxWx3'),
    (np.zeros((4, 4, 3), np.float32), 'uint8'),
    ([[1, 2, 3]], 'numpy'),
])
def test_bad_arrays_raise_conversion_error(bad, reason):
    with pytest.raises(ConversionError, match=reason):
        image_to_msg(bad, stamp_from_seconds(0), 'eye')


@pytest.mark.parametrize('msg, reason', [
    (Image(height=2, width=2, encoding='bgr8', step=6, data=bytes(12)), 'encoding'),
    (Image(height=2, width=2, encoding='rgb8', step=6, data=bytes(11)), 'data bytes'),
    (Image(height=2, width=2, encoding='rgb8', step=5, data=bytes(10)), 'shorter than a row'),
])
def test_bad_images_raise_conversion_error(msg, reason):
    with pytest.raises(ConversionError, match=reason):
        msg_to_image(msg)


def test_camera_info_matches_the_intrinsics():
    k = CameraIntrinsics()
    msg = camera_info_msg(k, stamp_from_seconds(1.0), 'eye')
    assert (msg.width, msg.height) == (320, 240)
    np.testing.assert_allclose(np.reshape(msg.k, (3, 3)), k.matrix())
    assert list(msg.d) == [0.0] * 5
    assert msg.p[0] == k.fx and msg.p[2] == k.cx and msg.p[6] == k.cy


def test_joint_state_and_joint_command_messages():
    msg = joint_state_msg(['a', 'b'], np.array([0.1, 0.2]), np.array([0.0, 1.0]), stamp_from_seconds(3))
    assert list(msg.name) == ['a', 'b'] and list(msg.position) == [0.1, 0.2]
    with pytest.raises(ConversionError):
        joint_state_msg(['a'], [0.1, 0.2], [0.0], stamp_from_seconds(3))
    assert joint_command_from_msg(JointState(name=['a'], position=[0.5])) == (['a'], [0.5])
    with pytest.raises(ConversionError, match='empty'):
        joint_command_from_msg(JointState())
    with pytest.raises(ConversionError, match='2 joint names but 1 positions'):
        joint_command_from_msg(JointState(name=['a', 'b'], position=[0.5]))
