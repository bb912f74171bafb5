"""Motor primitives: the hand's Cartesian path home -> target -> home, and its joint path.

A cycle is two minimum-jerk segments of equal length, home -> target (PUSH, LIFT, MOVE_R...)
and target -> home (PULL, LOWER, MOVE_L...). An iterative action repeats the cycle three
times back to back, a non-iterative one does it once (paper Sect. 4.2.2). The orientation of
the hand's DH frame is the lexicon's fixed one throughout.

The joint path is the inverse kinematics of the hand path at every control tick, each solve
starting from the previous tick's joints so the path is continuous; the redundancy is
resolved towards the home posture, so every cycle leaves and returns to the same joints.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import ArmKinematics, IKSolution, axis_angle_quaternion
from .lexicon import Action, Lexicon
from .minjerk import min_jerk
from .world import TIME_STEP

ITERATIVE_REPETITIONS = 3
SINGLE_REPETITION = 1


@dataclass(frozen=True)
class PathTiming:
    """How fast the hand moves and how often the arm is commanded.

    Times are whole numbers of physics steps (1/240 s) so recordings are exact and
    reproducible: no sample falls between two steps.
    """
    cycle_steps: int = 360          # one home -> target -> home cycle: 1.5 s
    control_steps: int = 2          # a joint command every 2 physics steps: 1/120 s

    def __post_init__(self):
        if self.control_steps < 1 or self.cycle_steps % (2 * self.control_steps):
            raise ValueError(f'a cycle ({self.cycle_steps} steps) must split into two halves of '
                             f'whole control periods ({self.control_steps} steps)')

    @property
    def cycle_s(self) -> float:
        return self.cycle_steps * TIME_STEP

    @property
    def control_period_s(self) -> float:
        return self.control_steps * TIME_STEP

    @property
    def ticks_per_cycle(self) -> int:
        return self.cycle_steps // self.control_steps


@dataclass(frozen=True)
class MotorPrimitive:
    """One action's hand path: `repetitions` cycles between home and target."""
    action: str
    home: np.ndarray
    target: np.ndarray
    orientation: np.ndarray          # quaternion (x, y, z, w) of the hand DH frame
    repetitions: int
    timing: PathTiming

    @property
    def duration_steps(self) -> int:
        return self.repetitions * self.timing.cycle_steps

    @property
    def duration_s(self) -> float:
        return self.duration_steps * TIME_STEP

    def hand_position(self, t: float) -> np.ndarray:
        """Where the hand should be t seconds after the start (home outside [0, duration])."""
        cycle = self.timing.cycle_s
        if t <= 0.0 or t >= self.duration_s:
            return self.home.copy()
        phase = (t % cycle) / (0.5 * cycle)          # 0..1 going out, 1..2 coming back
        reach = min_jerk(phase) if phase <= 1.0 else 1.0 - min_jerk(phase - 1.0)
        return self.home + (self.target - self.home) * reach

    def cycle_waypoints(self) -> np.ndarray:
        """Hand positions at the end of every control period of one cycle (ticks x 3)."""
        period = self.timing.control_period_s
        ticks = self.timing.ticks_per_cycle
        # The last tick of a cycle is home itself (t = cycle_s is the start of the next).
        return np.array([self.hand_position(k * period) if k < ticks else self.home
                         for k in range(1, ticks + 1)])


def primitive_for(action: Action, lexicon: Lexicon, timing: PathTiming = PathTiming()) -> MotorPrimitive:
    return MotorPrimitive(action.name, np.array(lexicon.home), np.array(action.target),
                          axis_angle_quaternion(lexicon.orientation_axis_angle),
                          ITERATIVE_REPETITIONS if action.iterative else SINGLE_REPETITION, timing)


@dataclass(frozen=True)
class JointPath:
    """The joints that put the hand on a primitive's path, one row per control tick."""
    primitive: MotorPrimitive
    home_joints: np.ndarray          # IK of home: where every sequence starts and ends
    cycle_joints: np.ndarray         # ticks_per_cycle x 7, the end of each control period
    target_solution: IKSolution      # IK at the target, as reached along the path
    worst_position_error_m: float    # over every waypoint of the path

    def joints_at_tick(self, tick: int) -> np.ndarray:
        """Joint command for control tick `tick` (1-based: the end of that period)."""
        return self.cycle_joints[(tick - 1) % len(self.cycle_joints)]


def solve_home(kinematics: ArmKinematics, lexicon: Lexicon) -> IKSolution:
    """The home posture: best of seeded restarts; every sequence starts there."""
    orientation = axis_angle_quaternion(lexicon.orientation_axis_angle)
    solution = kinematics.solve_global(lexicon.home, orientation)
    kinematics.check_reachable(solution, f'home position {tuple(lexicon.home)}')
    return solution


def plan_joint_path(kinematics: ArmKinematics, primitive: MotorPrimitive, home: IKSolution) -> JointPath:
    """IK of every waypoint of one cycle, warm-started along the path from home.

    One cycle is enough: the repetitions follow the same Cartesian waypoints. The way back
    is the way out in reverse (a minimum-jerk segment is symmetric in time), so it reuses
    the outgoing solutions: the arm returns along the same joints and ends exactly at home,
    instead of taking another branch of the redundant arm's solutions on the way back.
    """
    what = f'action {primitive.action}: target {tuple(float(v) for v in primitive.target)}'
    # Reachability first, so a bad lexicon entry fails with its name rather than mid-path;
    # the restarts are only needed when the solve from home falls short.
    target_check = kinematics.solve(primitive.target, primitive.orientation, home.joints)
    if target_check.position_error_m > kinematics.settings.accept_m:
        target_check = kinematics.solve_global(primitive.target, primitive.orientation, home.joints)
    kinematics.check_reachable(target_check, what)
    waypoints = primitive.cycle_waypoints()
    half = len(waypoints) // 2
    q = home.joints
    outgoing, worst = [], 0.0
    for waypoint in waypoints[:half]:
        solution = kinematics.solve(waypoint, primitive.orientation, q)
        kinematics.check_reachable(solution, f'{what}: waypoint {tuple(np.round(waypoint, 4))}')
        worst = max(worst, solution.position_error_m)
        q = solution.joints
        outgoing.append(q)
    at_target = solution
    # Tick half + j of the way back is where tick half - j of the way out was; the last is home.
    back = outgoing[-2::-1] + [home.joints]
    return JointPath(primitive, home.joints.copy(), np.array(outgoing + back), at_target, worst)
