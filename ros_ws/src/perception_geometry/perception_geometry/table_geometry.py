"""The table seen from the eye: pixel <-> table-plane points, and a top-down (metric) view.

Sizes in pixels depend on how far the tool lies and how obliquely the eye looks at it, and
both change as the neck moves. The table is a known plane and the eye pose follows from the
neck angles, so the detector maps the tool's pixels onto the plane and measures it in
millimetres there: size and shape then no longer depend on where the tool lies or where the
head points. Pure numpy/OpenCV.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# Most tools' top faces lie this far above the table: the plane both perception nodes
# measure on (m).
TOOL_TOP_HEIGHT = 0.012


@dataclass(frozen=True)
class EyePose:
    """Eye position and world_from_camera rotation (columns: image right, image down, optical axis)."""
    position: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_gaze(cls, eye, gaze, up) -> 'EyePose':
        forward = np.asarray(gaze, float) / np.linalg.norm(gaze)
        right = np.cross(forward, up)
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        return cls(np.asarray(eye, float), np.column_stack([right, down, forward]))


@dataclass(frozen=True)
class TopView:
    """A binary top-down image of part of the plane: pixel (col, row) = origin + res * (col, row)."""
    mask: np.ndarray
    metres_per_px: float
    origin: tuple[float, float]


class TablePlane:
    """The horizontal plane z = height (world frame) as the eye with intrinsics K sees it."""

    def __init__(self, camera_matrix: np.ndarray, height: float):
        self.camera_matrix = np.asarray(camera_matrix, float)
        self.inverse_camera = np.linalg.inv(self.camera_matrix)
        self.height = float(height)

    def pixels_to_plane(self, eye: EyePose, pixels) -> np.ndarray:
        """(N, 2) pixels -> (N, 2) plane points (x, y); NaN where the ray misses the plane."""
        pixels = np.asarray(pixels, float).reshape(-1, 2)
        rays = eye.rotation @ self.inverse_camera @ np.vstack([pixels.T, np.ones(len(pixels))])
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (self.height - eye.position[2]) / rays[2]
        t = np.where(t > 0, t, np.nan)
        return (eye.position[:2, None] + rays[:2] * t).T

    def plane_to_pixels(self, eye: EyePose, points) -> np.ndarray:
        points = np.asarray(points, float).reshape(-1, 2)
        world = np.column_stack([points, np.full(len(points), self.height)])
        camera = (world - eye.position) @ eye.rotation  # = R^T (X - e), row-wise
        projected = camera @ self.camera_matrix.T
        return projected[:, :2] / projected[:, 2:3]

    def top_view(self, eye: EyePose, mask: np.ndarray, bbox, metres_per_px: float,
                 margin: float, max_side_px: int) -> TopView | None:
        """Warp the part of `mask` inside bbox (x, y, w, h) onto the plane, `metres_per_px` per pixel."""
        x, y, w, h = bbox
        corners = np.array([[x, y], [x + w, y], [x, y + h], [x + w, y + h]], float)
        ground = self.pixels_to_plane(eye, corners)
        if not np.all(np.isfinite(ground)):
            return None  # part of the blob lies above the horizon: not on the table
        low = ground.min(axis=0) - margin
        high = ground.max(axis=0) + margin
        size = np.ceil((high - low) / metres_per_px).astype(int)
        if np.any(size > max_side_px):
            return None
        # Homography image <- top view: p ~ K R^T (origin + res * (col, row), height) - e).
        plane_from_view = np.array([[metres_per_px, 0.0, low[0] - eye.position[0]],
                                    [0.0, metres_per_px, low[1] - eye.position[1]],
                                    [0.0, 0.0, self.height - eye.position[2]]])
        image_from_view = self.camera_matrix @ eye.rotation.T @ plane_from_view
        view = cv2.warpPerspective(mask.astype(np.uint8) * 255, image_from_view,
                                   (int(size[0]), int(size[1])),
                                   flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP)
        return TopView(view, metres_per_px, (float(low[0]), float(low[1])))
