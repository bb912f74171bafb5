"""The detector on frames rendered by the simulated iCub's own camera."""
import numpy as np
import pytest

from icub_sim.features import tool_features
from icub_sim.robot import ARM_JOINTS
from object_detector.detector import Status, segmented_image

# Forearm and hand across the right of the view (the benchmark's first raised pose).
ARM_OVER_TABLE = dict(zip(ARM_JOINTS, (-1.0, 0.2, 0.3, 0.8, 0.0, 0.0, 0.0)))


def look(world, kinematics, detector, neck=None):
    neck = neck or {}
    world.robot.reset({'neck_pitch': 0.0, 'neck_yaw': 0.0, **neck})
    return detector.detect(world.render(), kinematics.eye_pose(neck))


@pytest.mark.parametrize('name, x, y, yaw', [
    ('KNIFE', -0.31, 0.06, 0.3), ('PEN', -0.33, 0.02, -1.2), ('SLICER', -0.30, 0.05, 0.7),
    ('CRAYON', -0.28, 0.10, 2.5), ('NAIL', -0.35, 0.08, -2.0), ('HAMMER', -0.31, 0.04, 1.0),
])
def test_features_of_placed_tools_are_exact(neutral, kinematics, detector, name, x, y, yaw):
    neutral.place_tool(name, x, y, yaw)
    detection = look(neutral, kinematics, detector)
    assert detection.status is Status.TOOL, detection.summary()
    tool = neutral.lexicon.tool(name)
    assert np.array_equal(detection.features, tool_features(tool)), detection.summary()
    assert (detection.colour, detection.shape, detection.big) == (tool.colour, tool.shape, tool.is_big)


def test_size_does_not_depend_on_where_the_head_looks(neutral, kinematics, detector):
    # PIN (small, 25 cm2) seen from three neck poses: its pixel area changes, its size bit not.
    neutral.place_tool('PIN', -0.31, 0.06, 0.2)
    areas = []
    for neck in ({}, {'neck_pitch': 0.25, 'neck_yaw': -0.3}, {'neck_pitch': -0.12, 'neck_yaw': 0.2}):
        detection = look(neutral, kinematics, detector, neck)
        assert detection.status is Status.TOOL and detection.big is False, detection.summary()
        assert np.array_equal(detection.features, tool_features(neutral.lexicon.tool('PIN')))
        areas.append(detection.blob.area_px)
    assert max(areas) / min(areas) > 1.15  # the pixels did change


def test_empty_table_says_no_tool(neutral, kinematics, detector):
    detection = look(neutral, kinematics, detector)
    assert detection.status is Status.NO_TOOL and detection.features is None


def test_the_arm_over_the_table_is_not_a_tool(neutral, kinematics, detector):
    neutral.robot.reset(ARM_OVER_TABLE)
    detection = look(neutral, kinematics, detector)
    assert detection.status is Status.NO_TOOL, detection.summary()


def test_red_knife_beside_the_arm_is_still_a_knife(neutral, kinematics, detector):
    neutral.robot.reset(ARM_OVER_TABLE)
    neutral.place_tool('KNIFE', -0.31, 0.02, 0.3)
    detection = look(neutral, kinematics, detector)
    assert detection.status is Status.TOOL, detection.summary()
    assert np.array_equal(detection.features, tool_features(neutral.lexicon.tool('KNIFE')))
    assert detection.blob.area_px < 1500  # the knife's pixels only, none of the arm's


def test_a_tool_cut_by_the_border_gives_a_target_but_no_features(neutral, kinematics, detector):
    neutral.place_tool('SAW', -0.31, 0.06, 0.0)
    detection = look(neutral, kinematics, detector, {'neck_yaw': 0.55})
    assert detection.status is Status.AT_BORDER and detection.features is None
    assert detection.blob is not None


def test_segmented_image_shows_only_the_tool(neutral, kinematics, detector):
    neutral.place_tool('BLADE', -0.31, 0.06, 0.0)
    neutral.robot.reset({'neck_pitch': 0.0, 'neck_yaw': 0.0})
    rgb = neutral.render()
    detection = detector.detect(rgb, kinematics.eye_pose({}))
    image = segmented_image(rgb, detection)
    inside = detection.blob.mask
    outline = np.all(image == 255, axis=2)  # the white contour drawn on the tool's edge
    assert np.array_equal(image[inside & ~outline], rgb[inside & ~outline])
    assert not np.any(image[~inside & ~outline])
    assert outline.sum() < 0.5 * inside.sum()
