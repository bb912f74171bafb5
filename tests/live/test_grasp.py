"""The grasp that stands in for the paper's preprogrammed power and precision grips."""
import numpy as np
import pytest

from icub_sim.robot import ARM_JOINTS
from icub_sim.world import World

HOME_ARM = (-0.3825, 0.6300, 0.4692, 1.0091, -0.5201, -0.1597, 0.1044)  # hand at home
LIFTED_ARM = (-0.35, 0.76, 0.42, 1.35, -0.56, -0.24, 0.40)  # the hand raised 5 cm (HIT's target)


@pytest.fixture(scope='module')
def world():
    world = World.create()
    world.robot.reset(dict(zip(ARM_JOINTS, HOME_ARM)))
    yield world
    world.close()


def test_grasped_tool_moves_with_the_hand_and_goes_back_to_the_table(world):
    world.place_tool('HAMMER', -0.30, 0.05, 0.3)
    table_position = world.tool_pose()[0]
    world.grasp_tool('power')
    world.run_for(0.3)
    offset_before = world.tool_pose()[0] - world.robot.hand_pose()[0]
    world.robot.command(dict(zip(ARM_JOINTS, LIFTED_ARM)), 0.5, world.time)
    world.run_for(1.0)
    offset_after = world.tool_pose()[0] - world.robot.hand_pose()[0]
    assert world.tool_pose()[0][2] > table_position[2] + 0.08, 'the tool left the table'
    assert np.linalg.norm(offset_after - offset_before) < 0.01, 'the tool stayed in the hand'
    assert world.release_tool()
    world.run_for(0.2)
    assert np.allclose(world.tool_pose()[0], table_position, atol=0.005)


def test_precision_grip_holds_further_from_the_palm_than_power(world):
    distances = {}
    for grip in ('power', 'precision'):
        world.place_tool('PEN')
        world.grasp_tool(grip)
        world.run_for(0.2)
        distances[grip] = np.linalg.norm(world.tool_pose()[0] - world.robot.link_pose('r_hand')[0])
        world.release_tool()
    assert distances['precision'] > distances['power'] + 0.02


def test_bad_grasps_are_refused_without_changing_anything(world):
    world.clear_tool()
    with pytest.raises(ValueError, match='no tool'):
        world.grasp_tool('power')
    world.place_tool('KNIFE')
    with pytest.raises(ValueError, match='unknown grip'):
        world.grasp_tool('pinch')
    assert world.grasp is None
    world.grasp_tool('precision')
    with pytest.raises(ValueError, match='already holding KNIFE'):
        world.grasp_tool('power')
    assert world.release_tool() and not world.release_tool()
