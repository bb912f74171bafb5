"""The table, the tools and the head camera (no ROS)."""
import numpy as np
import pytest

from icub_sim.camera import CameraIntrinsics
from icub_sim.robot import HEAD_LINK
from icub_sim.world import TABLE_TOP_Z, World


def changed_pixels(a, b, threshold=30):
    return np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > threshold


def project(world, point):
    """Pixel (u, v) of a world point through the camera pose and the pinhole K."""
    eye, gaze, up = world.camera.pose(*world.robot.link_pose(HEAD_LINK))
    z = gaze / np.linalg.norm(gaze)
    y = -up / np.linalg.norm(up)          # image rows grow downwards
    x = np.cross(y, z)
    p = np.asarray(point) - eye
    camera_point = np.array([p @ x, p @ y, p @ z])
    return world.camera.intrinsics.matrix() @ (camera_point / camera_point[2])


def test_intrinsics_are_the_simulated_icub_eye():
    k = CameraIntrinsics()
    assert (k.width, k.height) == (320, 240)
    assert (k.fx, k.fy, k.cx, k.cy) == (343.12, 343.12, 160.0, 120.0)
    np.testing.assert_allclose(k.matrix(), [[343.12, 0, 160], [0, 343.12, 120], [0, 0, 1]])


def test_render_is_rgb8_320x240(fresh_world):
    image = fresh_world.render()
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8


def test_empty_table_fills_the_view(fresh_world):
    image = fresh_world.render()
    table = np.array(fresh_world.client.getVisualShapeData(fresh_world.table_id)[0][7][:3]) * 255
    near_table = np.abs(image.astype(float) - table).sum(axis=2) < 60
    assert near_table.mean() > 0.8


@pytest.mark.parametrize('name', ['KNIFE', 'HAMMER', 'PEN', 'STONE'])
def test_a_placed_tool_appears_where_the_camera_model_projects_it(fresh_world, name):
    world = fresh_world
    empty = world.render()
    x, y = -0.31, 0.06
    body = world.place_tool(name, x, y)
    seen = changed_pixels(world.render(), empty)
    assert seen.sum() > 50, f'{name} not visible'
    rows, cols = np.nonzero(seen)
    low, high = world.client.getAABB(body)
    corners = [project(world, (cx, cy, cz)) for cx in (low[0], high[0])
               for cy in (low[1], high[1]) for cz in (low[2], high[2])]
    us, vs = [c[0] for c in corners], [c[1] for c in corners]
    # The blob lies inside the projection of the tool's bounding box and spans most of it;
    # a wrong focal length or principal point puts its edges tens of pixels off.
    margin = 4
    assert min(us) - margin <= cols.min() and cols.max() <= max(us) + margin
    assert min(vs) - margin <= rows.min() and rows.max() <= max(vs) + margin
    assert cols.max() - cols.min() > 0.6 * (max(us) - min(us))
    assert rows.max() - rows.min() > 0.6 * (max(vs) - min(vs))


def test_every_lexicon_tool_can_be_built_and_rests_on_the_table(fresh_world):
    world = fresh_world
    for tool in world.lexicon.tools:
        world.place_tool(tool.name)
        world.run_for(0.3)
        position, _ = world.tool_pose()
        assert world.tool_name == tool.name
        assert abs(position[2] - TABLE_TOP_Z) < 0.01, f'{tool.name} fell or floats at z={position[2]}'
    assert world.client.getNumBodies() == 3  # robot, table, one tool: replacing removes


def test_tools_differ_in_colour(fresh_world):
    world = fresh_world
    colours = {tuple(np.round(world.client.getVisualShapeData(world.place_tool(t.name))[0][7][:3], 2))
               for t in world.lexicon.tools}
    assert len(colours) >= 6


def test_unknown_tool_and_off_table_positions_change_nothing(fresh_world):
    world = fresh_world
    world.place_tool('KNIFE')
    with pytest.raises(KeyError, match='SPOON'):
        world.place_tool('SPOON')
    with pytest.raises(ValueError, match='off the table'):
        world.place_tool('SAW', 2.0, 0.0)
    assert world.tool_name == 'KNIFE' and world.tool_id is not None


def test_clear_tool_empties_the_table(fresh_world):
    world = fresh_world
    world.place_tool('SAW')
    world.clear_tool()
    assert world.tool_name is None and world.tool_pose() is None
    assert world.client.getNumBodies() == 2


def test_camera_moves_with_the_neck(fresh_world):
    world = fresh_world
    before = world.render()
    world.robot.reset({'neck_yaw': 0.4})
    assert changed_pixels(world.render(), before).mean() > 0.05


def test_snapshot_makes_a_replica_look_the_same(fresh_world):
    world = fresh_world
    world.place_tool('HAMMER', -0.3, 0.1, 0.5)
    world.robot.reset({'r_shoulder_pitch': -0.6, 'r_elbow': 1.2, 'neck_pitch': -0.2})
    world.run_for(0.1)
    replica = World.create(physics=False)
    try:
        replica.apply_snapshot(world.snapshot())
        assert replica.tool_name == 'HAMMER'
        np.testing.assert_array_equal(replica.render(), world.render())
        replica.apply_snapshot(World.snapshot(world).__class__(world.snapshot().joint_positions))
        assert replica.tool_name is None
    finally:
        replica.close()
