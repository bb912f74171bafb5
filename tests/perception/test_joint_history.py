"""JointHistory says why it refuses a joint state; what it accepts it records."""
import pytest

from perception_geometry.joint_history import JointHistory


@pytest.mark.parametrize('names, positions, reason', [
    (['neck_pitch', 'neck_yaw'], [0.1], '2 names but 1 positions'),
    (['r_elbow'], [0.3], 'none of the joints neck_pitch, neck_yaw'),
    (['neck_pitch', 'r_elbow'], [float('nan'), 0.0], 'non-finite positions'),
])
def test_a_refused_joint_state_is_not_recorded(names, positions, reason):
    history = JointHistory(['neck_pitch', 'neck_yaw'])
    assert history.refusal(names, positions) == reason
    assert not history.add(1.0, names, positions) and len(history) == 0


def test_other_joints_may_be_anything():
    history = JointHistory(['neck_pitch'])
    assert history.refusal(['neck_pitch', 'r_elbow'], [0.2, float('nan')]) is None
    assert history.add(1.0, ['neck_pitch', 'r_elbow'], [0.2, float('nan')])
    assert history.latest() == {'neck_pitch': 0.2}
