"""Recording an action from the simulated arm's joint encoders.

The joint path of a primitive (primitives.plan_joint_path) is streamed to the physics
world's arm as position commands, one per control period, and the arm moves under gravity
with its position controllers (World.step). What is recorded is what the encoders read
(ICubRobot.positions), sampled at k * T / steps, k = 0..steps: 13 rows for 12 network steps.

Every recording starts from the same saved physics state (home posture, settled), with the
clock at zero, so a recording depends only on its own action and never on which actions
were recorded before it. No wall clock, no randomness: the same inputs give the same floats.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .primitives import JointPath
from .robot import ARM_JOINTS
from .world import TIME_STEP, World

NETWORK_STEPS = 12
SETTLE_STEPS = 120   # 0.5 s holding home before the clock starts, to let gravity sag settle


@dataclass(frozen=True)
class Recording:
    action: str
    duration_s: float
    sample_times_s: np.ndarray     # steps + 1 times
    joints_rad: np.ndarray         # (steps + 1) x 7 encoder readings
    hand_positions: np.ndarray     # (steps + 1) x 3 hand DH frame position from the encoders
    trace_times_s: np.ndarray      # every control tick, for plots and checks
    trace_joints_rad: np.ndarray   # encoder readings at every control tick
    trace_hand: np.ndarray         # hand DH frame position at every control tick
    max_tracking_error_rad: float  # encoder vs commanded joints, worst over the trace


class ArmRecorder:
    """Plays joint paths on a physics world's right arm and reads its encoders."""

    def __init__(self, world: World, home_joints, steps: int = NETWORK_STEPS,
                 joints: tuple[str, ...] = ARM_JOINTS):
        if not world.physics:
            raise ValueError('recording needs a world with physics: encoders of a teleported arm '
                             'would only repeat the commands')
        self.world = world
        self.robot = world.robot
        self.steps = steps
        self.joints = joints
        self.home_joints = np.asarray(home_joints, dtype=float)
        self._settled_state: int | None = None

    def _start_from_home(self) -> None:
        """Home posture, settled, clock at zero: the same state before every recording."""
        if self._settled_state is None:
            self.robot.reset(dict(zip(self.joints, self.home_joints)))
            self.world.time = 0.0
            self.world.step(SETTLE_STEPS)
            self._settled_state = self.world.client.saveState()
        else:
            self.world.client.restoreState(self._settled_state)
            self.robot.reset(dict(zip(self.joints, self.home_joints)))
            self.world.client.restoreState(self._settled_state)  # reset() zeroed velocities
        self.world.time = 0.0

    def record(self, path: JointPath) -> Recording:
        primitive = path.primitive
        timing = primitive.timing
        total_steps = primitive.duration_steps
        if total_steps % self.steps:
            raise ValueError(f'{primitive.action}: {total_steps} physics steps do not split into '
                             f'{self.steps} equal time steps')
        sample_every = total_steps // self.steps
        self._start_from_home()
        samples, hand, trace_t, trace_q, trace_hand = [], [], [], [], []
        worst_tracking = 0.0
        tick = 0
        for step in range(total_steps + 1):
            if step % sample_every == 0:
                samples.append(self.robot.positions(self.joints))
                hand.append(self.robot.hand_pose()[0])
            if step % timing.control_steps == 0:
                encoders = self.robot.positions(self.joints)
                trace_t.append(step * TIME_STEP)
                trace_q.append(encoders)
                trace_hand.append(self.robot.hand_pose()[0])
                commanded = self.home_joints if tick == 0 else path.joints_at_tick(tick)
                worst_tracking = max(worst_tracking, float(np.max(np.abs(encoders - commanded))))
                if step < total_steps:
                    tick += 1
                    self.robot.command(dict(zip(self.joints, path.joints_at_tick(tick))),
                                       timing.control_period_s, self.world.time)
            if step < total_steps:
                self.world.step()
        return Recording(primitive.action, total_steps * TIME_STEP,
                         np.arange(self.steps + 1) * sample_every * TIME_STEP,
                         np.array(samples), np.array(hand), np.array(trace_t), np.array(trace_q),
                         np.array(trace_hand), worst_tracking)
