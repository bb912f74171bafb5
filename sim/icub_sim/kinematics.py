"""Inverse kinematics of the iCub's right hand over the 7 arm joints, torso held still.

The end-effector is the hand's DH frame (ICubRobot.hand_pose), the frame the paper's Table 1
positions and fixed orientation refer to. Position is the primary task and the orientation
a secondary one solved in the null space of the position task (task-priority damped least
squares, Nakamura/Chiaverini): when the arm cannot hold the paper's orientation exactly at a
position, it gets as close as it can without giving up position accuracy. A third, weakest
term pulls the arm towards a rest posture, so that the one redundant degree of freedom does
not drift along a path and the same hand pose always gives the same joints.

The solver teleports the joints of a robot that should live in a kinematics-only client
(World.create(physics=False)): it never moves a robot that is being simulated.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .robot import ARM_JOINTS, LINK_FRAME_ORN, LINK_FRAME_POS, ICubRobot

JOINT_AXIS = 13  # index in getJointInfo's tuple
POS_ROWS, ORN_ROWS = slice(0, 3), slice(3, 6)


class UnreachableError(ValueError):
    """A hand position that inverse kinematics cannot reach within the tolerance."""


@dataclass(frozen=True)
class IKSettings:
    """How hard the solver tries. The defaults reach Table 1 to well below a micrometre."""
    position_tolerance_m: float = 1e-6   # stop iterating below this position error
    orientation_tolerance_rad: float = 1e-5  # and this orientation error,
    step_tolerance_rad: float = 1e-7     # or once the joints stop moving
    max_iterations: int = 300
    damping: float = 0.1                 # of the damped pseudo-inverses (smooths paths near limits)
    max_step_rad: float = 0.2            # largest joint change per iteration
    posture_gain: float = 0.05           # weak pull towards the rest posture (null space)
    restarts: int = 8                    # random initial postures tried by solve_global
    seed: int = 20170101                 # of the restarts: solutions are reproducible
    accept_m: float = 0.005              # a pose further than this is unreachable


@dataclass(frozen=True)
class IKSolution:
    joints: np.ndarray                   # 7 arm joint angles, radians, ARM_JOINTS order
    position: np.ndarray                 # hand DH frame position reached (root_link, m)
    position_error_m: float              # distance to the requested position
    orientation_error_rad: float         # angle between reached and requested orientation
    iterations: int


def axis_angle_quaternion(axis_angle) -> np.ndarray:
    """(ax, ay, az, theta) -> quaternion (x, y, z, w); the axis need not be unit length."""
    axis = np.asarray(axis_angle[:3], dtype=float)
    norm = np.linalg.norm(axis)
    if norm == 0.0:
        raise ValueError(f'orientation axis must not be zero: {tuple(axis_angle)}')
    half = 0.5 * float(axis_angle[3])
    return np.array([*(axis / norm * np.sin(half)), np.cos(half)])


def quaternion_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rotation_error(current_q, desired_q) -> np.ndarray:
    """Rotation vector (world frame) that turns the current orientation into the desired one."""
    r = quaternion_matrix(desired_q) @ quaternion_matrix(current_q).T
    cos_angle = np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    sin_angle = np.sin(angle)
    if sin_angle < 1e-9:
        if angle < 1e-6:
            return 0.5 * axis  # small angle: the skew part is the rotation vector
        # Half a turn: axis from the symmetric part.
        k = np.argmax(np.diag(r))
        column = (r[:, k] + np.eye(3)[:, k]) / np.sqrt(2.0 * (1.0 + r[k, k]))
        return angle * column
    return angle * axis / (2.0 * sin_angle)


def damped_pinv(matrix: np.ndarray, damping: float) -> np.ndarray:
    rows = matrix.shape[0]
    return matrix.T @ np.linalg.inv(matrix @ matrix.T + damping ** 2 * np.eye(rows))


class ArmKinematics:
    """Forward kinematics, Jacobian and IK of the right hand DH frame for one robot."""

    def __init__(self, robot: ICubRobot, settings: IKSettings = IKSettings(),
                 joints: tuple[str, ...] = ARM_JOINTS, rest=None):
        self.robot = robot
        self.client = robot.client
        self.settings = settings
        self.joints = joints
        self.lower = np.array([robot.limits(n)[0] for n in joints])
        self.upper = np.array([robot.limits(n)[1] for n in joints])
        # The posture the redundancy is resolved towards (mid-range unless told otherwise).
        self.rest = 0.5 * (self.lower + self.upper) if rest is None else np.asarray(rest, dtype=float)
        self._link_indices = [robot.joints[n].index for n in joints]
        axes = [np.asarray(self.client.getJointInfo(robot.body_id, i)[JOINT_AXIS]) for i in self._link_indices]
        self._axes = [axis / np.linalg.norm(axis) for axis in axes]  # the URDF's are not all unit

    # --- forward ------------------------------------------------------------------------
    def set_joints(self, q) -> None:
        self.client.resetJointStatesMultiDof(self.robot.body_id, self._link_indices,
                                             [[float(v)] for v in q])

    def forward(self, q):
        """Hand DH frame position and quaternion for arm joints q (other joints as they are)."""
        self.set_joints(q)
        return self.robot.hand_pose()

    def jacobian(self, q) -> np.ndarray:
        """6x7 geometric Jacobian (linear; angular) of the hand DH frame, world frame.

        A revolute joint's frame is its child link's URDF frame, where its axis is given.
        """
        hand_pos, _ = self.forward(q)
        states = self.client.getLinkStates(self.robot.body_id, self._link_indices,
                                           computeForwardKinematics=True)
        axes = np.array([quaternion_matrix(state[LINK_FRAME_ORN]) @ axis
                         for state, axis in zip(states, self._axes)])
        origins = np.array([state[LINK_FRAME_POS] for state in states])
        return np.vstack([np.cross(axes, hand_pos - origins).T, axes.T])

    # --- inverse ------------------------------------------------------------------------
    def solve(self, position, orientation_q, initial) -> IKSolution:
        """Task-priority damped least squares from `initial` (7 joint angles)."""
        s = self.settings
        target = np.asarray(position, dtype=float)
        q = np.clip(np.asarray(initial, dtype=float), self.lower, self.upper)
        iteration = 0
        for iteration in range(1, s.max_iterations + 1):
            pos, orn = self.forward(q)
            position_error = target - pos
            orientation_error = rotation_error(orn, orientation_q)
            if (np.linalg.norm(position_error) < s.position_tolerance_m
                    and np.linalg.norm(orientation_error) < s.orientation_tolerance_rad):
                break
            step = self._step(q, position_error, orientation_error)
            q = np.clip(q + step, self.lower, self.upper)
            if np.max(np.abs(step)) < s.step_tolerance_rad:
                break  # converged as far as the arm allows
        return self._solution(q, target, orientation_q, iteration)

    def _step(self, q, position_error, orientation_error) -> np.ndarray:
        """One task-priority step; joints pinned at a limit they would pass are left out."""
        jacobian = self.jacobian(q)
        free = np.ones(len(q), dtype=bool)
        limit = self.settings.max_step_rad
        for _ in range(len(q)):
            step = self._prioritised_step(jacobian * free, q, position_error, orientation_error) * free
            largest = np.max(np.abs(step))
            if largest > limit:
                step *= limit / largest
            passing = ((q + step < self.lower) | (q + step > self.upper)) & free
            if not passing.any():
                break
            free &= ~passing
        return step

    def _prioritised_step(self, jacobian, q, position_error, orientation_error) -> np.ndarray:
        damping = self.settings.damping
        j_pos, j_orn = jacobian[POS_ROWS], jacobian[ORN_ROWS]
        identity = np.eye(len(q))
        j_pos_pinv = damped_pinv(j_pos, damping)
        step = j_pos_pinv @ position_error
        # Exact projectors (undamped pseudo-inverses): a damped one leaks into the higher task.
        null_pos = identity - np.linalg.pinv(j_pos) @ j_pos
        step = step + null_pos @ damped_pinv(j_orn @ null_pos, damping) @ (orientation_error - j_orn @ step)
        # The posture term lives in the null space of both tasks.
        both = np.vstack([j_pos, j_orn])
        null_both = identity - np.linalg.pinv(both) @ both
        return step + self.settings.posture_gain * null_both @ (self.rest - q)

    def _solution(self, q, target, orientation_q, iterations) -> IKSolution:
        pos, orn = self.forward(q)
        return IKSolution(q.copy(), pos, float(np.linalg.norm(target - pos)),
                          float(np.linalg.norm(rotation_error(orn, orientation_q))), iterations)

    def solve_global(self, position, orientation_q, initial=None) -> IKSolution:
        """Best of a solve from `initial` (default: mid-range) and seeded random restarts.

        Best = smallest position error, rounded to 0.1 mm, then smallest orientation error.
        """
        s = self.settings
        rng = np.random.default_rng(s.seed)
        starts = [self.rest if initial is None else np.asarray(initial, dtype=float)]
        starts += [rng.uniform(self.lower, self.upper) for _ in range(s.restarts)]
        solutions = [self.solve(position, orientation_q, start) for start in starts]
        return min(solutions, key=lambda sol: (round(sol.position_error_m, 4), sol.orientation_error_rad))

    def check_reachable(self, solution: IKSolution, what: str) -> None:
        """UnreachableError naming `what` when the solution misses by more than accept_m."""
        if solution.position_error_m > self.settings.accept_m:
            closest = ', '.join(f'{v:.3f}' for v in solution.position)
            raise UnreachableError(
                f'{what} is out of reach of the right hand: the closest it gets is ({closest}), '
                f'{solution.position_error_m * 1000:.1f} mm away (tolerance '
                f'{self.settings.accept_m * 1000:.1f} mm)')
