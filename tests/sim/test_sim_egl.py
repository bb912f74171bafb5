"""The EGL renderer (PyBullet's plugin on Mesa's llvmpipe): same scene as the TinyRenderer,
no shadow pass, exact mesh culling in a worker, clear errors when it cannot run."""
import ctypes
import os

import numpy as np
import pybullet
import pytest

from icub_sim import egl
from icub_sim.render_process import RenderError, RenderPool, RenderSettings
from icub_sim.robot import ARM_JOINTS, HEAD_LINK, NECK_JOINTS
from icub_sim.world import World

ARM_IN_VIEW = {'r_shoulder_pitch': -0.44, 'r_shoulder_roll': 0.75, 'r_shoulder_yaw': 0.76, 'r_elbow': 1.0}
SEGMENTATION = 4


@pytest.fixture(scope='module')
def egl_world():
    world = World.create(physics=False, renderer='egl')
    yield world
    world.close()


def segmentation(world):
    k = world.camera.intrinsics
    result = world.client.getCameraImage(
        k.width, k.height, world.camera.view_matrix(*world.robot.link_pose(HEAD_LINK)),
        k.projection_matrix(), renderer=pybullet.ER_TINY_RENDERER)
    return np.asarray(result[SEGMENTATION]).reshape(k.height, k.width)


def test_egl_draws_the_same_scene_as_the_tiny_renderer(fresh_world, egl_world):
    fresh_world.place_tool('KNIFE', -0.3, 0.05, 0.3)
    fresh_world.robot.reset(ARM_IN_VIEW)
    egl_world.apply_snapshot(fresh_world.snapshot())
    tiny, other = fresh_world.render(), egl_world.render()
    assert other.shape == tiny.shape == (240, 320, 3) and other.dtype == np.uint8
    assert not np.array_equal(tiny, other)  # really another renderer: other shading
    # Same geometry: which body each pixel shows agrees almost everywhere, and each body's
    # silhouette lies within a pixel (the two differ by half a pixel in their pixel centres).
    tiny_ids, egl_ids = segmentation(fresh_world), segmentation(egl_world)
    assert np.mean(tiny_ids == egl_ids) > 0.98
    for body in (fresh_world.tool_id, fresh_world.robot.body_id, fresh_world.table_id):
        tiny_mask, egl_mask = tiny_ids == body, egl_ids == body
        assert tiny_mask.sum() > 500
        assert (tiny_mask & egl_mask).sum() / (tiny_mask | egl_mask).sum() > 0.85
        shift = np.mean(np.nonzero(egl_mask), axis=1) - np.mean(np.nonzero(tiny_mask), axis=1)
        assert np.all(np.abs(shift) < 1.0), f'body {body} moved by {shift} px'


def test_the_shadow_pass_is_off_once_loaded(egl_world):
    real = os.path.realpath(egl.plugin_path())
    flag = ctypes.c_uint8.from_address(egl._load_base(real) + egl._symbol_offset(real, egl.SHADOW_FLAG_SYMBOL))
    assert flag.value == 0


def test_the_arm_casts_no_shadow_on_the_table(fresh_world, egl_world):
    # With the shadow pass on, moving the arm would darken table pixels outside its own
    # silhouette; without it, only pixels the arm covers (in either pose) change.
    fresh_world.place_tool('KNIFE')
    frames, robot_pixels = [], np.zeros((240, 320), bool)
    for pose in (ARM_IN_VIEW, {name: 0.0 for name in ARM_JOINTS}):
        fresh_world.robot.reset(pose)
        egl_world.apply_snapshot(fresh_world.snapshot())
        frames.append(egl_world.render().astype(int))
        robot_pixels |= segmentation(egl_world) == egl_world.robot.body_id
    grown = robot_pixels.copy()
    for axis in (0, 1):
        for step in (-1, 1):
            grown |= np.roll(robot_pixels, step, axis=axis)
    changed = np.abs(frames[0] - frames[1]).max(axis=2) > 0
    assert changed.sum() > 1000  # the arm did move in the view
    assert not (changed & ~grown).any()


def test_egl_culling_in_a_worker_never_changes_a_pixel(fresh_world, egl_world):
    world, robot = fresh_world, fresh_world.robot
    world.place_tool('SAW')
    rng = np.random.default_rng(3)
    with RenderPool(RenderSettings(renderer='egl')) as pool:
        pool.wait_ready()
        for trial in range(4):
            pose = {name: rng.uniform(*robot.limits(name)) for name in ARM_JOINTS}
            pose.update({name: 0.0 for name in NECK_JOINTS} if trial % 2 else
                        {name: rng.uniform(*robot.limits(name)) for name in NECK_JOINTS})
            robot.reset(pose)
            egl_world.apply_snapshot(world.snapshot())  # no culling in this replica
            np.testing.assert_array_equal(pool.render(world.snapshot()), egl_world.render(),
                                          err_msg=f'pose {pose}')


def test_an_unknown_renderer_is_refused_in_the_world_and_the_worker():
    with pytest.raises(ValueError, match="unknown renderer 'vulkan'; renderers are tiny, egl"):
        World.create(renderer='vulkan')
    pool = RenderPool(RenderSettings(renderer='vulkan')).start()
    try:
        with pytest.raises(RenderError, match="could not start: ValueError: unknown renderer 'vulkan'"):
            pool.wait_ready(30)
    finally:
        pool.close()


def test_missing_egl_libraries_name_the_packages(monkeypatch):
    monkeypatch.setattr(egl.ctypes.util, 'find_library', lambda name: None)
    with pytest.raises(egl.RendererUnavailable, match='libegl1 libegl-mesa0 libgl1-mesa-dri'):
        egl.check_libraries()
