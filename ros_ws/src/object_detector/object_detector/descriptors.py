"""A rotation-invariant description of a tool's top-down silhouette, in millimetres.

Computed on the metric top view (table_geometry.TopView), so absolute sizes are meaningful:
the descriptor mixes sizes (area, the sides of the smallest enclosing rectangle), topology
(holes), convexity (solidity, deep concavities) and the first Hu moments.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

from perception_geometry.table_geometry import TopView

NAMES = ('log_area_cm2', 'holes', 'hole_fraction', 'solidity', 'extent', 'log_long_mm',
         'log_short_mm', 'hu1', 'hu2', 'hu3', 'hu4', 'deep_concavities', 'compactness')
MIN_HOLE_MM2 = 40.0        # smaller enclosed gaps are rendering seams, not holes
DEEP_CONCAVITY_MM = 4.0    # a notch deeper than this counts (the comb's gaps, the ell's corner)


class DescriptorError(ValueError):
    """The top view holds no usable silhouette."""


def describe(view: TopView) -> np.ndarray:
    mm_per_px = view.metres_per_px * 1000.0
    mm2_per_px = mm_per_px ** 2
    mask = (view.mask > 0).astype(np.uint8)
    contours, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise DescriptorError('empty top view')
    outer_ids = [i for i in range(len(contours)) if hierarchy[0][i][3] < 0]
    outer_id = max(outer_ids, key=lambda i: cv2.contourArea(contours[i]))
    outer = contours[outer_id]
    hole_areas = [cv2.contourArea(contours[i]) * mm2_per_px for i in range(len(contours))
                  if hierarchy[0][i][3] == outer_id]
    holes = [a for a in hole_areas if a >= MIN_HOLE_MM2]
    area = float(mask.sum()) * mm2_per_px
    outer_area = cv2.contourArea(outer) * mm2_per_px
    if area <= 0 or outer_area <= 0:
        raise DescriptorError('degenerate silhouette')
    hull = cv2.convexHull(outer)
    hull_area = cv2.contourArea(hull) * mm2_per_px
    (_, _), (side_a, side_b), _ = cv2.minAreaRect(outer)
    long_mm = max(side_a, side_b) * mm_per_px + mm_per_px
    short_mm = min(side_a, side_b) * mm_per_px + mm_per_px
    hu = cv2.HuMoments(cv2.moments(mask, binaryImage=True)).ravel()
    hu_log = [-math.copysign(1.0, h) * math.log10(abs(h)) if h != 0 else 0.0 for h in hu[:4]]
    perimeter = cv2.arcLength(outer, True) * mm_per_px
    return np.array([
        math.log(area / 100.0),
        float(len(holes)),
        sum(holes) / outer_area,
        outer_area / hull_area if hull_area > 0 else 1.0,
        outer_area / (long_mm * short_mm),
        math.log(long_mm),
        math.log(short_mm),
        *hu_log,
        float(_deep_concavities(outer, hull_area, mm_per_px)),
        perimeter ** 2 / (4 * math.pi * outer_area),
    ])


def _deep_concavities(outer, hull_area: float, mm_per_px: float) -> int:
    hull_idx = cv2.convexHull(outer, returnPoints=False)
    if hull_idx is None or len(hull_idx) < 3 or len(outer) < 4:
        return 0
    try:
        defects = cv2.convexityDefects(outer, np.sort(hull_idx, axis=0))
    except cv2.error:  # self-intersecting hull order on tiny contours
        return 0
    if defects is None:
        return 0
    depth_mm = defects.reshape(-1, 4)[:, 3] / 256.0 * mm_per_px
    return int(np.sum(depth_mm > DEEP_CONCAVITY_MM))
