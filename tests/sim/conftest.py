"""One physics world and one render-only world per test module: loading the URDF takes ~0.4 s."""
import pytest

from icub_sim.world import World


@pytest.fixture(scope='module')
def world():
    w = World.create()
    yield w
    w.close()


@pytest.fixture
def fresh_world(world):
    """The module's world with no tool and every joint back at zero (its start pose)."""
    world.clear_tool()
    world.robot.reset({name: 0.0 for name in world.robot.joint_names})
    world.robot.command({}, 0.0, world.time)
    return world
