"""Finding the tool in a camera frame: colour thresholds, then the largest blob.

The table is beige (saturation about 40 of 255) and the tools are saturated colours
(saturation 224-235 on every face the renderer shades). The iCub's own arm is a dark red of
saturation about 210 whatever its lighting, with the same hue as the RED tools (KNIFE, PEN):
so pixels in the red hue band need a saturation above `red_min_saturation`, which keeps the
arm out, while other hues only need to be clearly coloured. Pixels that are red and
arm-saturated form the arm mask, which tells when the arm touches (may cover) the tool.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

HUE_FULL = 256  # OpenCV's *_FULL conversions map hue to 0..255


@dataclass(frozen=True)
class SegmentationParams:
    min_saturation: int = 120       # coloured vs the beige table and the grey hand parts
    min_value: int = 50             # too dark to trust the hue
    red_hue_halfwidth: int = 12     # the red band, around hue 0, where the arm lives
    red_min_saturation: int = 218   # tools ~234, the arm ~210
    arm_min_saturation: int = 150   # red pixels between this and red_min_saturation: the arm
    min_blob_px: int = 60           # smaller blobs are specks, not tools
    arm_touch_px: int = 2           # tool within this many px of arm pixels: maybe occluded


@dataclass
class Blob:
    mask: np.ndarray            # HxW bool, the tool's pixels
    area_px: int
    centroid: tuple[float, float]   # (u, v)
    bbox: tuple[int, int, int, int]  # x, y, w, h
    touches_border: bool
    touches_arm: bool


def hsv_planes(rgb: np.ndarray):
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV_FULL)
    return hsv[:, :, 0], hsv[:, :, 1], hsv[:, :, 2]


def red_band(hue: np.ndarray, halfwidth: int) -> np.ndarray:
    return (hue <= halfwidth) | (hue >= HUE_FULL - halfwidth)


def tool_and_arm_masks(rgb: np.ndarray, params: SegmentationParams):
    """Two uint8 masks (0/255): pixels that may be a tool, pixels of the robot's arm."""
    hue, sat, val = hsv_planes(rgb)
    red = red_band(hue, params.red_hue_halfwidth)
    coloured = (sat >= params.min_saturation) & (val >= params.min_value)
    tool = coloured & (~red | (sat >= params.red_min_saturation))
    arm = red & (sat >= params.arm_min_saturation) & (sat < params.red_min_saturation) & (
        val >= params.min_value)
    return tool.astype(np.uint8) * 255, arm.astype(np.uint8) * 255


def find_tool(rgb: np.ndarray, params: SegmentationParams = SegmentationParams()) -> Blob | None:
    """The largest tool-coloured blob, or None when no blob is big enough."""
    tool_mask, arm_mask = tool_and_arm_masks(rgb, params)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(tool_mask, connectivity=8)
    if count <= 1:
        return None
    areas = stats[1:, cv2.CC_STAT_AREA]
    best = 1 + int(np.argmax(areas))
    area = int(stats[best, cv2.CC_STAT_AREA])
    if area < params.min_blob_px:
        return None
    x, y, w, h = (int(stats[best, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
    mask = labels == best
    height, width = mask.shape
    border = x == 0 or y == 0 or x + w >= width or y + h >= height
    return Blob(mask, area, (float(centroids[best, 0]), float(centroids[best, 1])), (x, y, w, h),
                border, _touches(mask, arm_mask, (x, y, w, h), params.arm_touch_px))


def _touches(mask: np.ndarray, arm_mask: np.ndarray, bbox, margin: int) -> bool:
    # Only the neighbourhood of the blob matters: dilate it there and look for arm pixels.
    x, y, w, h = bbox
    height, width = mask.shape
    x0, y0 = max(x - margin, 0), max(y - margin, 0)
    x1, y1 = min(x + w + margin, width), min(y + h + margin, height)
    local = mask[y0:y1, x0:x1].astype(np.uint8)
    kernel = np.ones((2 * margin + 1, 2 * margin + 1), np.uint8)
    grown = cv2.dilate(local, kernel)
    return bool(np.any(grown & (arm_mask[y0:y1, x0:x1] > 0)))
