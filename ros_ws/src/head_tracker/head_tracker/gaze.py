"""Where the neck must point so that a pixel comes to the image centre (no rclpy, no simulator).

Like iKinGazeCtrl's lookAtMonoPixel: the target pixel is turned into a 3D fixation point,
the intersection of its ray (through the intrinsics K, from the eye pose the frame was taken
in) with the table plane, or a point `fallback_depth` along the ray when the ray misses the
table. Then Gauss-Newton on (neck_pitch, neck_yaw) moves that point's projection onto the
image centre. The eye pose for given neck angles comes from a function passed in (the URDF
kinematics in the node, anything in the tests), so the eye's offset from the neck axes and
the camera's downward tilt are all accounted for: no blind gain.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from perception_geometry.table_geometry import EyePose, TablePlane

PITCH, YAW = 'neck_pitch', 'neck_yaw'
EyePoseFn = Callable[[dict], EyePose]


@dataclass(frozen=True)
class GazeSolverParams:
    fallback_depth: float = 0.5    # m along the ray when it does not meet the table
    max_depth: float = 2.0         # a table point further than this is treated as a miss
    iterations: int = 8
    tolerance_px: float = 0.05
    finite_step: float = 1e-4      # rad, for the numerical Jacobian


def project(camera_matrix: np.ndarray, eye: EyePose, point) -> np.ndarray:
    camera = eye.rotation.T @ (np.asarray(point, float) - eye.position)
    pixel = camera_matrix @ camera
    return pixel[:2] / pixel[2]


def fixation_point(plane: TablePlane, eye: EyePose, pixel, params: GazeSolverParams) -> np.ndarray:
    """The 3D point the pixel looks at: on the table plane, else fallback_depth along the ray."""
    ray = eye.rotation @ plane.inverse_camera @ np.array([pixel[0], pixel[1], 1.0])
    ray /= np.linalg.norm(ray)
    if abs(ray[2]) > 1e-9:
        t = (plane.height - eye.position[2]) / ray[2]
        if 0.0 < t <= params.max_depth:
            return eye.position + t * ray
    return eye.position + params.fallback_depth * ray


def solve_gaze(eye_pose: EyePoseFn, plane: TablePlane, neck: dict, pixel, centre,
               params: GazeSolverParams = GazeSolverParams()) -> dict:
    """Neck angles (all of `neck`, pitch and yaw changed) that bring `pixel` to `centre`."""
    point = fixation_point(plane, eye_pose(neck), pixel, params)
    centre = np.asarray(centre, float)
    q = dict(neck)
    for _ in range(params.iterations):
        error = project(plane.camera_matrix, eye_pose(q), point) - centre
        if np.linalg.norm(error) < params.tolerance_px:
            break
        jacobian = np.empty((2, 2))
        for column, joint in enumerate((PITCH, YAW)):
            nudged = dict(q)
            nudged[joint] = q.get(joint, 0.0) + params.finite_step
            jacobian[:, column] = (project(plane.camera_matrix, eye_pose(nudged), point) - centre
                                   - error) / params.finite_step
        step = np.linalg.lstsq(jacobian, -error, rcond=None)[0]
        q[PITCH] = q.get(PITCH, 0.0) + float(step[0])
        q[YAW] = q.get(YAW, 0.0) + float(step[1])
    return q
