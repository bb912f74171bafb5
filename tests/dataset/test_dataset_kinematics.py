"""Inverse kinematics of the right hand's DH frame: Table 1 and home within 5 mm."""
import numpy as np
import pytest

from icub_sim.kinematics import (
    ArmKinematics,
    UnreachableError,
    axis_angle_quaternion,
    quaternion_matrix,
    rotation_error,
)
from icub_sim.primitives import solve_home
from icub_sim.world import World

BOUND_M = 0.005


@pytest.fixture(scope='module')
def kinematics(lexicon):
    world = World.create(lexicon, physics=False)
    yield ArmKinematics(world.robot)
    world.close()


def test_home_and_every_target_within_bound(recorded, lexicon):
    assert recorded.home_position_error_m < BOUND_M
    assert len(recorded.actions) == len(lexicon.actions)
    for action in recorded.actions:
        assert action.target_position_error_m < BOUND_M, action.name
        assert action.worst_path_position_error_m < BOUND_M, action.name


def test_reported_joints_really_put_the_hand_there(kinematics, recorded, lexicon):
    """Forward kinematics of the stored solutions, independent of the solver's own report."""
    position, _ = kinematics.forward(recorded.home_joints_rad)
    assert np.linalg.norm(position - np.array(lexicon.home)) < BOUND_M
    for action in recorded.actions:
        position, _ = kinematics.forward(action.target_joints_rad)
        assert np.linalg.norm(position - np.array(action.target)) < BOUND_M, action.name


def test_solutions_respect_joint_limits(kinematics, recorded):
    for action in recorded.actions:
        q = action.target_joints_rad
        assert np.all(q >= kinematics.lower - 1e-12) and np.all(q <= kinematics.upper + 1e-12)


def test_home_holds_the_papers_orientation(kinematics, lexicon):
    home = solve_home(kinematics, lexicon)
    _, orientation = kinematics.forward(home.joints)
    wanted = axis_angle_quaternion(lexicon.orientation_axis_angle)
    assert np.linalg.norm(rotation_error(orientation, wanted)) < 1e-3
    assert home.orientation_error_rad < 1e-3


def test_jacobian_matches_finite_differences(kinematics):
    """Central differences of forward kinematics (PyBullet's poses are single precision)."""
    q = kinematics.rest + 0.1
    jacobian = kinematics.jacobian(q)
    eps = 1e-3
    for k in range(len(q)):
        plus, minus = q.copy(), q.copy()
        plus[k] += eps
        minus[k] -= eps
        (p_plus, o_plus), (p_minus, o_minus) = kinematics.forward(plus), kinematics.forward(minus)
        np.testing.assert_allclose(jacobian[:3, k], (p_plus - p_minus) / (2 * eps), atol=1e-3)
        np.testing.assert_allclose(jacobian[3:, k], rotation_error(o_minus, o_plus) / (2 * eps), atol=1e-3)


def test_unreachable_position_is_reported_with_its_name(kinematics, lexicon):
    orientation = axis_angle_quaternion(lexicon.orientation_axis_angle)
    solution = kinematics.solve((0.5, 0.5, 0.5), orientation, kinematics.rest)
    with pytest.raises(UnreachableError, match='far target'):
        kinematics.check_reachable(solution, 'far target')


def test_rotation_error_is_the_rotation_between_orientations():
    a = axis_angle_quaternion((0.12, 0.76, -0.64, 3.0))
    assert np.linalg.norm(rotation_error(a, a)) < 1e-9
    b = axis_angle_quaternion((0.0, 0.0, 1.0, 0.3))
    np.testing.assert_allclose(rotation_error(np.array([0, 0, 0, 1.0]), b), [0, 0, 0.3], atol=1e-9)
    r = quaternion_matrix(a)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
