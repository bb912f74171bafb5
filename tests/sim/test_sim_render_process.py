"""The render worker: a spawned process drawing the physics world's snapshots (no ROS)."""
import os
import signal

import numpy as np
import pytest

from icub_sim.render_process import (
    LEGS_CULLED_FROM_NECK_PITCH,
    RENDER_NICENESS,
    MeshCulling,
    RenderError,
    RenderPool,
    RenderProcess,
    outside_view,
)
from icub_sim.robot import ARM_JOINTS, HEAD_LINK, NECK_JOINTS
from icub_sim.world import World


@pytest.fixture(scope='module')
def renderer():
    process = RenderProcess().start()
    process.wait_ready()
    yield process
    process.close()


def test_worker_frames_equal_the_physics_world_render(renderer, fresh_world):
    world = fresh_world
    world.place_tool('KNIFE', -0.3, 0.05, 0.3)
    world.robot.reset({'r_shoulder_pitch': -0.5, 'r_shoulder_roll': 0.5, 'r_elbow': 1.1})
    world.run_for(0.2)
    frame = renderer.render(world.snapshot())
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8
    np.testing.assert_array_equal(frame, world.render())


@pytest.mark.parametrize('neck', [(LEGS_CULLED_FROM_NECK_PITCH, 0.0, 0.0), (0.0, 0.35, 0.87),
                                  (0.38, -0.35, -0.87), (-0.6, 0.0, 0.0), (-0.4, 0.0, 0.87)])
def test_culling_never_changes_a_pixel_over_the_neck_range(renderer, fresh_world, neck):
    world = fresh_world
    world.robot.reset(dict(zip(NECK_JOINTS, neck)))
    np.testing.assert_array_equal(renderer.render(world.snapshot()), world.render())


def test_culling_never_changes_a_pixel_in_random_poses(renderer, fresh_world):
    world, robot = fresh_world, fresh_world.robot
    world.place_tool('SAW')
    rng = np.random.default_rng(7)
    for trial in range(12):
        pose = {name: rng.uniform(*robot.limits(name)) for name in ARM_JOINTS + NECK_JOINTS}
        if trial % 2:
            pose.update({name: 0.0 for name in NECK_JOINTS})  # the usual view of the table
        robot.reset(pose)
        np.testing.assert_array_equal(renderer.render(world.snapshot()), world.render(),
                                      err_msg=f'pose {pose}')


def test_culling_hides_what_the_eye_cannot_see_at_the_table_view(fresh_world):
    replica = World.create(physics=False)
    try:
        replica.apply_snapshot(fresh_world.snapshot())
        culling = MeshCulling(replica)
        culling.update(0.0)
        names = {index: name for name, index in replica.robot.links.items()}
        hidden = {names.get(link, 'base') for link in culling.hidden}
        assert {'head', 'l_upper_leg', 'r_lower_leg'} <= hidden
        assert 'r_hand' not in hidden  # in view, at the table's edge
        replica.robot.reset({'neck_pitch': -0.6})  # looking down at its own body
        culling.update(-0.6)
        assert 'l_upper_leg' not in {names.get(link, 'base') for link in culling.hidden}
    finally:
        replica.close()


def test_outside_view(fresh_world):
    world = fresh_world
    eye, gaze, up = world.camera.pose(*world.robot.link_pose(HEAD_LINK))
    k = world.camera.intrinsics
    ahead = eye + 0.4 * gaze / np.linalg.norm(gaze)
    assert not outside_view(np.array([ahead]), eye, gaze, up, k)
    assert outside_view(np.array([eye - 0.3 * gaze]), eye, gaze, up, k)           # behind
    assert outside_view(np.array([ahead + 0.5 * up, ahead + 0.6 * up]), eye, gaze, up, k)  # above
    # A box straddling the view is not culled even if every corner is outside it.
    side = np.cross(gaze, up)
    assert not outside_view(np.array([ahead + side, ahead - side]), eye, gaze, up, k)


def test_one_request_at_a_time(renderer, fresh_world):
    renderer.request(fresh_world.snapshot())
    with pytest.raises(RenderError, match='already'):
        renderer.request(fresh_world.snapshot())
    renderer.receive()
    assert not renderer.poll()
    with pytest.raises(RenderError, match='no frame was requested'):
        renderer.receive()


def test_a_killed_worker_is_reported_not_hung_on(fresh_world):
    process = RenderProcess().start()
    try:
        process.wait_ready()
        os.kill(process._process.pid, signal.SIGKILL)
        process._process.join(5)
        with pytest.raises(RenderError):
            process.render(fresh_world.snapshot(), timeout=5)
    finally:
        process.close()
    assert not process.alive()


def test_close_ends_the_worker(fresh_world):
    process = RenderProcess().start()
    process.wait_ready()
    pid = process._process.pid
    process.close()
    assert not process.alive()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_a_pool_hands_frames_back_in_the_order_asked(fresh_world):
    world = fresh_world
    world.place_tool('KNIFE')
    poses = [{'r_shoulder_pitch': -0.5, 'r_elbow': 1.1}, {'neck_yaw': 0.4}, {'neck_pitch': -0.3}]
    with RenderPool(workers=2) as pool:
        pool.wait_ready()
        snapshots, expected = [], []
        for pose in poses:
            world.robot.reset({name: 0.0 for name in world.robot.joint_names} | pose)
            snapshots.append(world.snapshot())
            expected.append(world.render())
        pool.request(snapshots[0], 'first')
        pool.request(snapshots[1], 'second')
        assert pool.in_flight == 2 and not pool.can_request()
        with pytest.raises(RenderError, match='busy'):
            pool.request(snapshots[2], 'third')
        got = []
        while len(got) < 2:
            if pool.poll():
                got.append(pool.receive())
        assert [tag for _, tag in got] == ['first', 'second']
        for (frame, _), want in zip(got, expected):
            np.testing.assert_array_equal(frame, want)
        assert pool.can_request()
        np.testing.assert_array_equal(pool.render(snapshots[2]), expected[2])
        pool.render(snapshots[2])  # one at a time, yet the workers take turns
        assert pool.frames_drawn == [2, 2]


def test_workers_run_below_their_parent(renderer):
    parent = os.getpriority(os.PRIO_PROCESS, 0)
    assert os.getpriority(os.PRIO_PROCESS, renderer._process.pid) == min(19, parent + RENDER_NICENESS)


def test_a_pool_needs_a_worker():
    with pytest.raises(ValueError, match='at least 1'):
        RenderPool(workers=0)
