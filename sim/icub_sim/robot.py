"""The iCub robot: loading the real URDF into a PyBullet client, its joints, limits and control.

The robot is a class apart from the world: it gets the client it lives in and owns nothing
else. Set-points are reached along minimum-jerk trajectories, as on the real iCub.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet

from .minjerk import min_jerk

DEFAULT_MODEL = 'iCubGazeboV2_7'
ARM_JOINTS = ('r_shoulder_pitch', 'r_shoulder_roll', 'r_shoulder_yaw', 'r_elbow',
              'r_wrist_prosup', 'r_wrist_pitch', 'r_wrist_yaw')
NECK_JOINTS = ('neck_pitch', 'neck_roll', 'neck_yaw')
TORSO_JOINTS = ('torso_pitch', 'torso_roll', 'torso_yaw')
HEAD_LINK = 'head'
HAND_LINK = 'r_hand'
# The hand's DH frame (the paper's end-effector) was merged into r_hand; in the URDF it sits
# at this offset from r_hand (joint r_hand_dh_frame_fixed_joint).
HAND_DH_XYZ = (-0.0577, -0.0056, 0.0137)
HAND_DH_RPY = (-np.pi / 2, -0.2618, np.pi)
# Position control needs this much force to hold the arm against gravity (measured).
MOTOR_FORCE = 500.0

# pybullet.getJointInfo / getLinkState tuple indices, named.
JOINT_INDEX, JOINT_NAME, JOINT_TYPE = 0, 1, 2
JOINT_LOWER, JOINT_UPPER, JOINT_LINK_NAME = 8, 9, 12
LINK_FRAME_POS, LINK_FRAME_ORN = 4, 5
STATE_POS, STATE_VEL = 0, 1


@contextlib.contextmanager
def quiet_stdio():
    """Silence the C++ side of PyBullet, which prints hundreds of lines per URDF load."""
    saved = [os.dup(1), os.dup(2)]
    with open(os.devnull, 'w') as devnull:
        try:
            os.dup2(devnull.fileno(), 1)
            os.dup2(devnull.fileno(), 2)
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def resolved_urdf(model: str = DEFAULT_MODEL) -> Path:
    """The icub-models URDF with package://iCub/ rewritten to the installed share folder.

    Written once per model and installation to a cache file, since PyBullet needs a path.
    """
    import icub_models
    source = Path(str(icub_models.get_model_file(model)))
    if not source.exists():
        raise FileNotFoundError(f'iCub model {model!r} not found in icub-models')
    share = source.parents[3]  # .../share/iCub/robots/<model>/model.urdf -> .../share
    text = source.read_text().replace('package://iCub/', f'{share}/iCub/')
    digest = hashlib.sha256(text.encode()).hexdigest()[:12]
    target = Path(tempfile.gettempdir()) / f'icub_sim-{model}-{digest}.urdf'
    if not target.exists():
        partial = target.with_suffix(f'.{os.getpid()}.part')
        partial.write_text(text)
        partial.replace(target)  # atomic: concurrent loaders never read half a file
    return target


@dataclass(frozen=True)
class JointInfo:
    name: str
    index: int
    lower: float
    upper: float


class ICubRobot:
    """A loaded iCub body in a client: joint map, limits, set-points and state."""

    def __init__(self, client, body_id: int):
        self.client = client
        self.body_id = body_id
        self.joints: dict[str, JointInfo] = {}
        self.links: dict[str, int] = {}
        for j in range(client.getNumJoints(body_id)):
            info = client.getJointInfo(body_id, j)
            self.links[info[JOINT_LINK_NAME].decode()] = j
            if info[JOINT_TYPE] != pybullet.JOINT_FIXED:
                name = info[JOINT_NAME].decode()
                self.joints[name] = JointInfo(name, j, info[JOINT_LOWER], info[JOINT_UPPER])
        self.joint_names = tuple(self.joints)
        self._indices = [self.joints[n].index for n in self.joint_names]
        count = len(self.joint_names)
        # Per-joint minimum-jerk segment: from start to goal in duration, starting at t0.
        self._start = np.zeros(count)
        self._goal = np.zeros(count)
        self._t0 = np.zeros(count)
        self._duration = np.zeros(count)
        self._dh_offset = (HAND_DH_XYZ, client.getQuaternionFromEuler(HAND_DH_RPY))

    @classmethod
    def load(cls, client, model: str = DEFAULT_MODEL) -> 'ICubRobot':
        with quiet_stdio():
            body = client.loadURDF(str(resolved_urdf(model)), useFixedBase=True,
                                   flags=pybullet.URDF_MERGE_FIXED_LINKS)
        return cls(client, body)

    # --- joints -------------------------------------------------------------------------
    def limits(self, name: str) -> tuple[float, float]:
        info = self.joints[name]
        return info.lower, info.upper

    def clamp(self, name: str, value: float) -> float:
        lower, upper = self.limits(name)
        return min(max(value, lower), upper)

    def positions(self, names=None) -> np.ndarray:
        names = self.joint_names if names is None else names
        states = self.client.getJointStates(self.body_id, [self.joints[n].index for n in names])
        return np.array([s[STATE_POS] for s in states])

    def velocities(self, names=None) -> np.ndarray:
        names = self.joint_names if names is None else names
        states = self.client.getJointStates(self.body_id, [self.joints[n].index for n in names])
        return np.array([s[STATE_VEL] for s in states])

    def reset(self, targets: dict[str, float]) -> None:
        """Teleport joints (no motion) and make that pose the held set-point."""
        for name, value in targets.items():
            value = self.clamp(name, value)
            self.client.resetJointState(self.body_id, self.joints[name].index, value)
            k = self.joint_names.index(name)
            self._start[k] = self._goal[k] = value
            self._duration[k] = 0.0

    # --- control ------------------------------------------------------------------------
    def command(self, targets: dict[str, float], duration: float, now: float) -> None:
        """Move the named joints to `targets` (clamped to the URDF limits) in `duration` s."""
        reference = self.reference(now)
        for name, value in targets.items():
            k = self.joint_names.index(name)
            self._start[k] = reference[k]
            self._goal[k] = self.clamp(name, value)
            self._t0[k] = now
            self._duration[k] = max(duration, 0.0)

    def reference(self, now: float) -> np.ndarray:
        """The set-point of every joint at time `now` along its minimum-jerk segment."""
        with np.errstate(divide='ignore', invalid='ignore'):
            phase = np.where(self._duration > 0, (now - self._t0) / self._duration, 1.0)
        return self._start + (self._goal - self._start) * min_jerk(phase)

    def goals(self, names) -> np.ndarray:
        return np.array([self._goal[self.joint_names.index(n)] for n in names])

    def apply_motors(self, now: float) -> None:
        self.client.setJointMotorControlArray(
            self.body_id, self._indices, pybullet.POSITION_CONTROL,
            targetPositions=self.reference(now).tolist(),
            forces=[MOTOR_FORCE] * len(self._indices))

    # --- kinematics ---------------------------------------------------------------------
    def link_pose(self, link: str):
        state = self.client.getLinkState(self.body_id, self.links[link], computeForwardKinematics=True)
        return np.array(state[LINK_FRAME_POS]), np.array(state[LINK_FRAME_ORN])

    def hand_pose(self):
        """Position and quaternion of the right hand's DH frame in root_link (the world here)."""
        pos, orn = self.link_pose(HAND_LINK)
        pos, orn = self.client.multiplyTransforms(pos, orn, *self._dh_offset)
        return np.array(pos), np.array(orn)
