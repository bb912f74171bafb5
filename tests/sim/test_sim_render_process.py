"""The render worker: a spawned process drawing the physics world's snapshots (no ROS)."""
import os
import signal

import numpy as np
import pytest

from icub_sim.render_process import LEGS_CULLED_FROM_NECK_PITCH, RenderError, RenderProcess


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
def test_leg_culling_never_changes_a_pixel(renderer, fresh_world, neck):
    world = fresh_world
    world.robot.reset(dict(zip(('neck_pitch', 'neck_roll', 'neck_yaw'), neck)))
    np.testing.assert_array_equal(renderer.render(world.snapshot()), world.render())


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
