"""Segmentation on synthetic frames: tools are found, the robot's dark-red arm never is."""
import cv2
import numpy as np

from object_detector.segmentation import SegmentationParams, find_tool

TABLE = (198, 188, 169)      # the rendered beige table
RED_TOOL = (227, 19, 19)     # KNIFE/PEN top faces as rendered (saturation ~234)
RED_TOOL_SIDE = (140, 12, 12)
ARM = (159, 26, 26)          # the iCub arm: red hue, saturation ~210, any brightness
ARM_DARK = (96, 16, 16)
BLUE_TOOL = (24, 55, 235)


def table():
    image = np.zeros((240, 320, 3), np.uint8)
    image[:] = TABLE
    return image


def test_empty_table_has_no_tool():
    assert find_tool(table()) is None


def test_red_tool_found_with_its_darker_side_faces():
    image = table()
    image[100:110, 100:160] = RED_TOOL
    image[110:114, 100:160] = RED_TOOL_SIDE
    blob = find_tool(image)
    assert blob is not None and blob.area_px == 14 * 60
    assert abs(blob.centroid[0] - 129.5) < 0.01 and abs(blob.centroid[1] - 106.5) < 0.01
    assert not blob.touches_border and not blob.touches_arm


def test_the_arm_alone_is_not_a_tool_at_any_brightness():
    image = table()
    image[0:240, 220:320] = ARM
    image[60:180, 250:320] = ARM_DARK
    assert find_tool(image) is None


def test_red_tool_beside_the_arm_is_separated_and_flagged():
    image = table()
    image[:, 200:320] = ARM
    image[100:110, 150:199] = RED_TOOL       # one pixel gap to the arm
    blob = find_tool(image)
    assert blob is not None and blob.area_px == 10 * 49
    assert blob.touches_arm


def test_far_from_the_arm_is_not_flagged():
    image = table()
    image[:, 280:320] = ARM
    image[100:110, 50:100] = BLUE_TOOL
    blob = find_tool(image)
    assert blob is not None and not blob.touches_arm


def test_largest_blob_wins_and_specks_are_ignored():
    image = table()
    image[10:14, 10:14] = BLUE_TOOL          # 16 px speck
    assert find_tool(image) is None
    image[100:130, 100:140] = BLUE_TOOL
    blob = find_tool(image)
    assert blob.area_px == 1200


def test_blob_at_the_border_is_flagged():
    image = table()
    image[100:120, 0:30] = BLUE_TOOL
    assert find_tool(image).touches_border


def test_saturation_threshold_is_a_parameter():
    image = table()
    image[100:110, 100:160] = RED_TOOL
    strict = SegmentationParams(red_min_saturation=240)
    assert find_tool(image, strict) is None
    hsv = cv2.cvtColor(np.array([[RED_TOOL, ARM]], np.uint8), cv2.COLOR_RGB2HSV_FULL)[0]
    assert hsv[1, 1] < SegmentationParams().red_min_saturation <= hsv[0, 1]
