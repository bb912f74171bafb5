"""Checking bridge commands and converting joint messages, without a ROS graph."""
import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from icub_bridge.commands import RobotCommandError, parse_object_command, validate_joint_command
from icub_bridge.conversion import ConversionError, joint_command_from_msg, joint_state_msg
from icub_ros.stamps import stamp_from_seconds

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
    with pytest.raises(RobotCommandError, match=reason):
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
    with pytest.raises(RobotCommandError, match=reason):
        parse_object_command(text, TOOLS)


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
