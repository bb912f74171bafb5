"""Showing the robot a new action and recording it as the network will see it. Pure: no rclpy.

`Planner.plan` turns a checked request into the arm's path: the lexicon's motor primitive for the new
action (home -> target -> home, once or three times, icub_sim.primitives) solved by the same
IK as the data set's recording, sampled at the network's 12 steps. A target the hand cannot
reach, or a path outside the joints' limits, is refused before the arm moves.

`Demonstration` then walks the arm through it the way the grounding node walks it through a
command: one set-point per network step, the next once the arm has reached the last (or a
step's time-out passed) and at least a step period after it. What it records is what the
topics said: the joint states measured at each step (13 rows: home, then after each step)
and the detector's features, which must name the request's tool and stay the same from the
first step to the last (a tool moved or gone mid-way refuses the lesson).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from grounding_lab.data import STEPS

from .request import TeachError, TeachRequest, grown_lexicon

FEATURE_MATCH = 0.5    # the detector's codes are 0/1: a feature within this of the tool's names it


@dataclass(frozen=True)
class DemoPlan:
    request: TeachRequest
    home: np.ndarray            # (7,) rad: where the data set's every sequence starts
    setpoints: np.ndarray       # (STEPS, 7) rad: the arm after each network step
    duration_s: float           # the primitive's own duration (the data set's duration_s)
    hand_positions: np.ndarray  # (STEPS + 1, 3) m: the planned hand path at the samples


class Planner:
    """The kinematics world the paths are solved in and the home posture, made once: the first
    lesson need not wait for the robot model to load and home to be solved (seconds)."""

    def __init__(self, model: str):
        self.model = model
        self.world = self.home = None

    def warm(self, lexicon) -> None:
        from icub_sim.kinematics import ArmKinematics
        from icub_sim.primitives import solve_home
        from icub_sim.world import World
        if self.world is None:
            self.world = World.create(lexicon, self.model, physics=False)
            # Home is the lexicon's, which a lesson never changes: solved once.
            self.home = solve_home(ArmKinematics(self.world.robot), lexicon)

    def plan(self, request: TeachRequest, lexicon: dict, lower, upper) -> DemoPlan:
        """The checked request's path; TeachError if the lexicon rules, IK or the limits refuse
        it. lower, upper: the model's joint normalisation range, which its outputs cannot leave."""
        from icub_sim.kinematics import ArmKinematics, UnreachableError
        from icub_sim.lexicon import LexiconError, parse_lexicon
        from icub_sim.primitives import plan_joint_path, primitive_for
        from icub_sim.robot import ARM_JOINTS
        try:
            grown = parse_lexicon(grown_lexicon(request, lexicon), '<taught lexicon>')
        except LexiconError as err:
            raise TeachError(str(err)) from None
        self.warm(grown)
        kinematics = ArmKinematics(self.world.robot, rest=self.home.joints)
        primitive = primitive_for(grown.action(request.word), grown)
        try:
            path = plan_joint_path(kinematics, primitive, self.home)
        except UnreachableError as err:
            raise TeachError(str(err)) from None
        period = primitive.timing.control_period_s
        ticks = [round(k * primitive.duration_s / STEPS / period) for k in range(1, STEPS + 1)]
        setpoints = np.array([path.joints_at_tick(t) for t in ticks])
        hand = np.array([kinematics.forward(q)[0] for q in [self.home.joints, *setpoints]])
        limits = np.array([self.world.robot.limits(name) for name in ARM_JOINTS])
        check_within(setpoints, limits[:, 0], limits[:, 1], 'its joint limits')
        check_within(setpoints, lower, upper, "the model's joint range")
        return DemoPlan(request, self.home.joints.copy(), setpoints, primitive.duration_s, hand)

    def from_trajectory(self, request: TeachRequest, lexicon: dict, names, times, positions, lower,
                        upper) -> DemoPlan:
        """A user's joint trajectory (trajectory_msgs/JointTrajectory: `names`, each point's
        time from start and positions) as the demonstration: the arm goes home, then follows it
        sampled at the 12 steps (linear between its points, from home at time 0). The lexicon's
        target of the word is where it takes the hand farthest from home."""
        from icub_sim.kinematics import ArmKinematics
        from icub_sim.lexicon import parse_lexicon
        from icub_sim.robot import ARM_JOINTS
        joints = sampled_trajectory(names, times, positions)
        self.warm(parse_lexicon(lexicon, '<running lexicon>'))
        kinematics = ArmKinematics(self.world.robot, rest=self.home.joints)
        setpoints = resample(self.home.joints, *joints)
        limits = np.array([self.world.robot.limits(name) for name in ARM_JOINTS])
        check_within(setpoints, limits[:, 0], limits[:, 1], 'its joint limits')
        check_within(setpoints, lower, upper, "the model's joint range")
        hand = np.array([kinematics.forward(q)[0] for q in [self.home.joints, *setpoints]])
        target = hand[int(np.argmax(np.linalg.norm(hand - hand[0], axis=1)))]
        request = replace(request, target=tuple(round(float(v), 4) for v in target))
        return DemoPlan(request, self.home.joints.copy(), setpoints, float(joints[0][-1]), hand)

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None


def plan(request: TeachRequest, lexicon: dict, lower, upper, model: str) -> DemoPlan:
    """One path with a planner of its own (Planner.plan)."""
    planner = Planner(model)
    try:
        return planner.plan(request, lexicon, lower, upper)
    finally:
        planner.close()


def sampled_trajectory(names, times, positions) -> tuple[np.ndarray, np.ndarray]:
    """(times, (N, 7) arm joints) of a trajectory's points, checked; TeachError names the problem."""
    from icub_sim.robot import ARM_JOINTS
    names = list(names)
    missing = [j for j in ARM_JOINTS if j not in names]
    if missing:
        raise TeachError(f'the trajectory lacks the arm joint(s) {", ".join(missing)}')
    times = np.asarray(times, float)
    if len(times) < 2 or len(positions) != len(times):
        raise TeachError('the trajectory needs at least 2 points, each with a time from start and positions')
    try:
        rows = np.array([[p[names.index(j)] for j in ARM_JOINTS] for p in positions], float)
    except (IndexError, TypeError, ValueError):
        raise TeachError('every trajectory point needs a position for each of its joint names') from None
    if not (np.all(np.isfinite(rows)) and np.all(np.isfinite(times))):
        raise TeachError('the trajectory holds a value that is not a finite number')
    if times[0] < 0 or np.any(np.diff(times) <= 0):
        raise TeachError('the trajectory\'s times from start must rise from 0 or more, point by point')
    return times, rows


def resample(home, times, rows) -> np.ndarray:
    """The trajectory at the end of each of the 12 steps (k * T / 12), from home at time 0."""
    if times[0] > 0:
        times, rows = np.concatenate([[0.0], times]), np.vstack([home, rows])
    at = np.arange(1, STEPS + 1) * times[-1] / STEPS
    return np.column_stack([np.interp(at, times, rows[:, j]) for j in range(rows.shape[1])])


def check_within(setpoints, lower, upper, what: str) -> None:
    from icub_sim.robot import ARM_JOINTS
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    outside = (setpoints < lower - 1e-9) | (setpoints > upper + 1e-9)
    if outside.any():
        step, joint = np.argwhere(outside)[0]
        raise TeachError(f'the path leaves {what}: {ARM_JOINTS[joint]} at {setpoints[step, joint]:.3f} rad '
                         f'on step {step + 1} (range {lower[joint]:.3f}..{upper[joint]:.3f})')


def names_tool(features, tool_features) -> bool:
    return features is not None and len(features) == len(tool_features) and bool(
        np.all(np.abs(np.asarray(features, float) - np.asarray(tool_features, float)) < FEATURE_MATCH))


@dataclass(frozen=True)
class Recorded:
    joints_rad: np.ndarray      # (STEPS + 1, 7) measured
    sample_times_s: np.ndarray  # (STEPS + 1,) from the first sample
    features: np.ndarray        # what the detector said throughout


@dataclass(frozen=True)
class DemoTimes:
    step_period: float = 0.3     # s, the network's (RunnerConfig.step_period)
    reach_tolerance: float = 0.02  # rad on every joint: a step is reached
    step_timeout: float = 1.0    # s: a step that is not reached goes on after this
    home_timeout: float = 8.0    # s to bring the arm home before the demonstration
    feature_timeout: float = 2.0  # s: older features mean no tool in view
    joint_timeout: float = 1.0   # s: older joint states mean the robot is not heard


@dataclass
class Demonstration:
    """The arm walked through a plan; `tick` says what to send and when it is over.

    tick(now, joints, joints_at, features, features_at) -> ('setpoint', q) | ('done', Recorded) | None;
    a refusal is TeachError."""
    plan: DemoPlan
    tool_features: np.ndarray
    times: DemoTimes = field(default_factory=DemoTimes)
    step: int = -1               # -1: going home; k: k set-points sent
    sent_at: float | None = None
    started: float | None = None
    joints: list = field(default_factory=list)
    stamps: list = field(default_factory=list)
    seen: np.ndarray | None = None

    def tick(self, now, joints, joints_at, features, features_at):
        t = self.times
        if joints is None or now - joints_at > t.joint_timeout:
            raise TeachError('no joint states from the robot: the demonstration needs the arm')
        if features is None or now - features_at > t.feature_timeout or not names_tool(features,
                                                                                       self.tool_features):
            tool = self.plan.request.tool
            where = 'is not in view' if self.step <= 0 else 'left the view (or changed) during the demonstration'
            raise TeachError(f'{tool} {where}: place it on the table (scripts/place.sh {tool}) and teach again')
        if self.seen is None:
            self.seen = np.asarray(features, float)
        joints = np.asarray(joints, float)
        if self.sent_at is None:          # first tick: bring the arm home
            self.sent_at = self.started = now
            return ('setpoint', self.plan.home)
        target = self.plan.home if self.step < 0 else self.plan.setpoints[self.step - 1]
        reached = np.max(np.abs(joints - target)) <= t.reach_tolerance
        waited = now - self.sent_at
        if self.step < 0:
            if not reached:
                if waited > t.home_timeout:
                    raise TeachError(f'the arm did not reach home within {t.home_timeout:g} s')
                return None
            self._record(now, joints)
            return self._send(now, 0)
        if waited < t.step_period or (not reached and waited < t.step_timeout):
            return None
        self._record(now, joints)
        if self.step == STEPS:
            return ('done', Recorded(np.array(self.joints), np.array(self.stamps) - self.stamps[0], self.seen))
        return self._send(now, self.step)

    def _record(self, now, joints):
        self.joints.append(joints.copy())
        self.stamps.append(now)

    def _send(self, now, index):
        self.step = index + 1
        self.sent_at = now
        return ('setpoint', self.plan.setpoints[index])
