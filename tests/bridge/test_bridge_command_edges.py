"""The bridge's joint-command check at the edges of the limits: a position on a limit is
executed as sent and not warned about; a hair beyond it is clamped onto it, and said."""
import pytest

from icub_bridge.commands import validate_joint_command

LIMITS = {'neck_pitch': (-0.7, 0.38), 'neck_yaw': (-0.87, 0.87)}


@pytest.mark.parametrize('joint, position', [('neck_pitch', -0.7), ('neck_pitch', 0.38),
                                             ('neck_yaw', -0.87), ('neck_yaw', 0.87)])
def test_a_position_on_a_limit_is_kept_without_a_warning(joint, position):
    command = validate_joint_command([joint], [position], LIMITS, 'head')
    assert command.targets == {joint: position} and command.warnings == ()


@pytest.mark.parametrize('joint, position, clamped', [('neck_pitch', -0.7001, -0.7), ('neck_pitch', 0.3801, 0.38),
                                                      ('neck_yaw', -0.8701, -0.87), ('neck_yaw', 0.8701, 0.87)])
def test_a_hair_beyond_a_limit_is_clamped_onto_it_and_warned(joint, position, clamped):
    command = validate_joint_command([joint], [position], LIMITS, 'head')
    assert command.targets == {joint: clamped}
    assert len(command.warnings) == 1 and joint in command.warnings[0] and 'clamped' in command.warnings[0]


def test_each_joint_is_clamped_into_its_own_limits():
    command = validate_joint_command(['neck_yaw', 'neck_pitch'], [0.5, 0.5], LIMITS, 'head')
    assert command.targets == {'neck_yaw': 0.5, 'neck_pitch': 0.38} and len(command.warnings) == 1
