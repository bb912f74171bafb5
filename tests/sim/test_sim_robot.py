"""The real iCub URDF in PyBullet: joints, limits and min-jerk position control (no ROS)."""
import numpy as np
import pytest

from icub_sim.minjerk import MinJerkTrajectory, min_jerk
from icub_sim.robot import ARM_JOINTS, HEAD_LINK, NECK_JOINTS, TORSO_JOINTS, ICubRobot, resolved_urdf


def test_model_resolves_to_a_urdf_with_local_meshes():
    text = resolved_urdf().read_text()
    assert 'package://' not in text
    assert '<robot' in text


def test_unknown_model_is_named_in_the_error():
    with pytest.raises(Exception, match='NoSuchRobot'):
        resolved_urdf('NoSuchRobot')


def test_merged_model_has_the_paper_joints(world):
    robot = world.robot
    assert len(robot.joint_names) == 32
    for name in ARM_JOINTS + NECK_JOINTS + TORSO_JOINTS:
        assert name in robot.joints
    indices = [robot.joints[n].index for n in robot.joint_names]
    assert len(set(indices)) == len(indices)
    assert HEAD_LINK in robot.links and 'r_hand' in robot.links


def test_joint_map_indices_are_pybullet_joints_with_those_names(world):
    robot = world.robot
    for name in ARM_JOINTS + NECK_JOINTS:
        info = world.client.getJointInfo(robot.body_id, robot.joints[name].index)
        assert info[1].decode() == name


def test_limits_are_the_urdf_ones_and_clamp(world):
    robot = world.robot
    for name in ARM_JOINTS + NECK_JOINTS:
        lower, upper = robot.limits(name)
        assert lower < upper
        assert robot.clamp(name, upper + 1.0) == upper
        assert robot.clamp(name, lower - 1.0) == lower
        assert robot.clamp(name, (lower + upper) / 2) == (lower + upper) / 2
    # r_elbow cannot straighten fully: its lower limit is 15 degrees.
    assert robot.limits('r_elbow')[0] == pytest.approx(np.radians(15), abs=1e-3)


def test_reset_clamps_into_the_limits(fresh_world):
    robot = fresh_world.robot
    robot.reset({'r_elbow': -3.0, 'neck_yaw': 5.0})
    assert robot.positions(['r_elbow'])[0] == pytest.approx(robot.limits('r_elbow')[0])
    assert robot.positions(['neck_yaw'])[0] == pytest.approx(robot.limits('neck_yaw')[1])


def test_min_jerk_profile():
    s = np.linspace(0, 1, 101)
    y = min_jerk(s)
    assert y[0] == 0 and y[-1] == 1
    assert y[50] == pytest.approx(0.5)
    assert np.all(np.diff(y) >= 0)
    velocity = np.gradient(y, s)
    assert abs(velocity[0]) < 1e-3 and abs(velocity[-1]) < 1e-3
    assert velocity.argmax() == 50  # bell-shaped, peak speed halfway
    assert min_jerk(-1.0) == 0 and min_jerk(2.0) == 1


def test_min_jerk_trajectory_samples_between_start_and_goal():
    traj = MinJerkTrajectory([0.0, 1.0], [1.0, -1.0], duration=2.0, t0=10.0)
    np.testing.assert_allclose(traj.sample(10.0), [0.0, 1.0])
    np.testing.assert_allclose(traj.sample(11.0), [0.5, 0.0])
    np.testing.assert_allclose(traj.sample(13.0), [1.0, -1.0])
    assert traj.finished(12.0) and not traj.finished(11.9)


def test_command_follows_min_jerk_and_reaches_the_goal(fresh_world):
    world, robot = fresh_world, fresh_world.robot
    robot.reset({'r_elbow': 0.5})
    goal = {'r_shoulder_pitch': -0.8, 'r_elbow': 1.2, 'neck_yaw': 0.3}
    robot.command(goal, 1.0, world.time)
    start = world.time
    world.run_for(0.5)
    halfway = robot.reference(world.time)
    k = robot.joint_names.index('r_elbow')
    assert halfway[k] == pytest.approx(0.5 + 0.7 * min_jerk((world.time - start) / 1.0), abs=1e-9)
    world.run_for(1.5)
    reached = robot.positions(list(goal))
    np.testing.assert_allclose(reached, list(goal.values()), atol=0.01)


def test_command_is_clamped_to_the_limits(fresh_world):
    world, robot = fresh_world, fresh_world.robot
    robot.command({'r_elbow': 9.0}, 0.5, world.time)
    assert robot.goals(['r_elbow'])[0] == robot.limits('r_elbow')[1]


def test_position_control_holds_the_arm_against_gravity(fresh_world):
    world, robot = fresh_world, fresh_world.robot
    pose = dict(zip(ARM_JOINTS, (-0.44, 0.75, 0.76, 1.01, -0.79, -0.28, 0.01)))
    robot.reset(pose)
    world.run_for(1.0)
    np.testing.assert_allclose(robot.positions(ARM_JOINTS), list(pose.values()), atol=0.01)


def test_a_second_robot_in_its_own_client_is_independent(world):
    import pybullet
    from pybullet_utils import bullet_client
    client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    try:
        other = ICubRobot.load(client)
        other.reset({'neck_yaw': 0.5})
        assert world.robot.positions(['neck_yaw'])[0] != pytest.approx(0.5)
    finally:
        client.disconnect()
