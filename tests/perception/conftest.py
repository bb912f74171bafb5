"""Shared, expensive objects for the perception tests: one world, one eye model, one detector."""
import pytest


@pytest.fixture(scope='session')
def world():
    from icub_sim.world import World
    world = World.create()
    yield world
    world.close()


@pytest.fixture(scope='session')
def kinematics():
    from perception_geometry.eye_kinematics import EyeKinematics
    kinematics = EyeKinematics.load()
    yield kinematics
    kinematics.close()


@pytest.fixture(scope='session')
def detector(world):
    from icub_sim.world import TABLE_TOP_Z
    from object_detector.calibrate import DEFAULT_MODEL_PATH
    from object_detector.detector import ObjectDetector
    from object_detector.shape_model import ShapeModel
    return ObjectDetector(world.lexicon, ShapeModel.load(DEFAULT_MODEL_PATH, world.lexicon.shapes),
                          world.camera.intrinsics.matrix(), TABLE_TOP_Z)


@pytest.fixture
def neutral(world):
    """Every joint at zero (as World.create leaves it), table empty, before and after the test.

    All joints, not only arm and neck: physics in an earlier test lets the torso drift a
    little, and the eye pose is computed for the torso at zero.
    """
    zero = {name: 0.0 for name in world.robot.joint_names}
    world.robot.reset(zero)
    world.clear_tool()
    yield world
    world.robot.reset(zero)
    world.clear_tool()
