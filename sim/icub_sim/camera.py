"""The head camera: a pinhole fixed to the iCub's `head` link, so it moves with the neck.

The merged URDF has no eye links; the camera stands where the eyes are (about 6 cm above
and 7 cm in front of the head link) and is verged down towards the table, since the eye
joints are not simulated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet

# In the head link frame: x points to the robot's left, y up, z forward (at neck zero).
EYE_OFFSET_HEAD = (0.0, 0.06, 0.07)
# How far below the head's forward axis the eye looks: at neck zero the optical axis meets
# the table top 30 cm in front of the waist.
GAZE_DOWN_RAD = math.radians(62.6)
IMAGE_RGBA = 2  # index of the pixel buffer in getCameraImage's result
# 'tiny': PyBullet's built-in TinyRenderer (CPU, the reference look). 'egl': its EGL plugin
# on Mesa's llvmpipe (icub_sim/egl.py), faster; different shading, same geometry.
RENDERERS = {'tiny': pybullet.ER_TINY_RENDERER, 'egl': pybullet.ER_BULLET_HARDWARE_OPENGL}


@dataclass(frozen=True)
class CameraIntrinsics:
    """Simulated iCub eye: 320x240, no distortion."""
    width: int = 320
    height: int = 240
    fx: float = 343.12
    fy: float = 343.12
    cx: float = 160.0
    cy: float = 120.0
    near: float = 0.02
    far: float = 3.0

    def projection_matrix(self) -> list[float]:
        """OpenGL projection (column-major) equivalent to this pinhole, principal point included."""
        w, h, n, f = self.width, self.height, self.near, self.far
        return [2 * self.fx / w, 0, 0, 0,
                0, 2 * self.fy / h, 0, 0,
                1 - 2 * self.cx / w, 2 * self.cy / h - 1, -(f + n) / (f - n), -1,
                0, 0, -2 * f * n / (f - n), 0]

    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


class HeadCamera:
    """Renders what the eye on the head link sees."""

    def __init__(self, intrinsics: CameraIntrinsics | None = None, renderer: str = 'tiny'):
        if renderer not in RENDERERS:
            raise ValueError(f'unknown renderer {renderer!r}; renderers are {", ".join(RENDERERS)}')
        self.intrinsics = intrinsics or CameraIntrinsics()
        self.renderer = renderer
        self._projection = self.intrinsics.projection_matrix()
        down, forward = math.sin(GAZE_DOWN_RAD), math.cos(GAZE_DOWN_RAD)
        self._gaze_head = (0.0, -down, forward)
        self._up_head = (0.0, forward, down)

    def pose(self, head_position, head_orientation):
        """Eye position, optical axis and up vector in the world, from the head link pose."""
        rotation = np.array(pybullet.getMatrixFromQuaternion(head_orientation)).reshape(3, 3)
        eye = np.asarray(head_position) + rotation @ np.array(EYE_OFFSET_HEAD)
        return eye, rotation @ np.array(self._gaze_head), rotation @ np.array(self._up_head)

    def view_matrix(self, head_position, head_orientation) -> list[float]:
        eye, gaze, up = self.pose(head_position, head_orientation)
        return pybullet.computeViewMatrix(eye.tolist(), (eye + gaze).tolist(), up.tolist())

    def render(self, client, head_position, head_orientation) -> np.ndarray:
        """An HxWx3 uint8 RGB image."""
        k = self.intrinsics
        result = client.getCameraImage(
            k.width, k.height, self.view_matrix(head_position, head_orientation), self._projection,
            renderer=RENDERERS[self.renderer], shadow=0, lightDirection=[0.3, 0.2, 1.0],
            flags=pybullet.ER_NO_SEGMENTATION_MASK)
        pixels = np.asarray(result[IMAGE_RGBA], dtype=np.uint8).reshape(k.height, k.width, 4)
        return np.ascontiguousarray(pixels[:, :, :3])
