"""The grounding node's rules, without ROS: accept a command, step it, finish or abort it.

CommandRunner is handed the time (seconds on one monotonic clock) and the inputs (joint
states, features, command strings, ticks) and answers with the effects the node must
publish, in order: statuses, set-points, grasps and words. Everything the robot is told, and
everything the user is told about it, is decided here, so the rules are unit-tested without
a graph (tests/live/test_runner.py) and the node only wires topics to it.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .live import Execution, LiveNetwork
from .verbal_command import CommandError, parse_command

ECHO_LIMIT = 80  # characters of a command echoed back; the rest is counted, not repeated


@dataclass(frozen=True)
class RunnerConfig:
    feature_timeout: float = 2.0   # s: features older than this mean no tool in view
    joint_timeout: float = 1.0     # s: joint states older than this mean the robot is not heard
    step_period: float = 0.3       # s: the shortest time between two network steps
    # The network was trained closed loop: the joints it reads are its own last output. So
    # a step waits until the arm is within reach_tolerance of the last set-point (a loaded
    # machine can slow the simulated arm), but never longer than step_timeout.
    reach_tolerance: float = 0.02  # rad, on every arm joint
    step_timeout: float = 1.0      # s


@dataclass(frozen=True)
class Status:
    state: str                     # ready / accepted / executing / done / rejected / aborted
    command: str
    fields: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Setpoint:
    positions: tuple[float, ...]   # rad, the arm joints in LiveNetwork order


@dataclass(frozen=True)
class Grasp:
    grip: str                      # power / precision / release


@dataclass(frozen=True)
class Words:
    text: str


@dataclass
class _Heard:
    """The latest value of an input and when it arrived (runner time)."""
    at: float = -math.inf
    value: np.ndarray | None = None


def echo(text) -> str:
    """A command as echoed in a status: at most ECHO_LIMIT characters, and the length beyond."""
    text = '' if text is None else str(text)
    if len(text) <= ECHO_LIMIT:
        return text
    return f'{text[:ECHO_LIMIT]}... ({len(text)} characters)'


class CommandRunner:
    def __init__(self, live: LiveNetwork, joint_names, config: RunnerConfig = RunnerConfig()):
        self.live = live
        self.joint_names = tuple(joint_names)
        self.config = config
        self.execution: Execution | None = None
        self.last_step_at = -math.inf
        self.features = _Heard()
        self.joints = _Heard()
        self.joint_stamp_ns = 0

    # --- inputs ------------------------------------------------------------------------
    def on_joint_state(self, now: float, names, positions, stamp_ns: int) -> list:
        """A joint state; the first one heard makes the runner 'ready'. Raises ValueError
        (with the reason) for a message that lacks the arm joints or is not finite."""
        index = {name: i for i, name in enumerate(names)}
        missing = [n for n in self.joint_names if n not in index]
        if missing:
            raise ValueError(f'no {", ".join(missing)} in the joint state')
        if len(positions) != len(names):
            raise ValueError(f'{len(names)} names but {len(positions)} positions')
        arm = np.array([positions[index[n]] for n in self.joint_names], dtype=float)
        if not np.all(np.isfinite(arm)):
            raise ValueError(f'non-finite arm joint positions {arm.tolist()}')
        first = self.joints.value is None
        self.joints = _Heard(now, arm)
        self.joint_stamp_ns = int(stamp_ns)
        # Clients can wait for 'ready' instead of guessing when the robot is heard.
        return [Status('ready', '')] if first else []

    def on_features(self, now: float, values) -> None:
        """The detector's 16 features, or none (no tool in view). ValueError for a bad message."""
        values = np.asarray(values, dtype=float)
        if values.size == 0:
            self.features = _Heard(now, None)
        elif values.size == self.live.feature_count and np.all(np.isfinite(values)):
            self.features = _Heard(now, np.round(values))
        else:
            raise ValueError(f'features of {values.size} values (expected {self.live.feature_count}, finite)')

    def on_command(self, now: float, text) -> list:
        try:
            command = parse_command(text, self.live.action_words, self.live.object_words)
            features, joints = self._check_ready(now)
        except CommandError as err:
            return [Status('rejected', echo(text), {'reason': str(err)})]
        self.execution = self.live.start(command, features, echo(text))
        accepted = Status('accepted', self.execution.text, {
            'words': command.text, 'grip': self.execution.grip, 'steps': self.execution.steps})
        # The first set-point goes out now, not a period later.
        return [accepted, Grasp(self.execution.grip), *self._step(now, joints)]

    def on_tick(self, now: float) -> list:
        """Called often (every few tens of ms): steps when a step is due, finishes after the
        last one."""
        if self.execution is None or not self._step_due(now):
            return []
        if self.execution.finished_stepping:
            return self._finish()
        return self._step(now, self.joints.value)

    def _step_due(self, now: float) -> bool:
        waited = now - self.last_step_at
        if waited < self.config.step_period:
            return False
        error = np.max(np.abs(self.joints.value - self.execution.setpoints[-1]))
        return error <= self.config.reach_tolerance or waited >= self.config.step_timeout

    # --- rules -------------------------------------------------------------------------
    def _check_ready(self, now: float):
        if self.execution is not None:
            raise CommandError(f'busy: executing "{self.execution.command.text}" (step '
                               f'{self.execution.step} of {self.execution.steps}); send it again when done')
        if self.features.value is None or now - self.features.at > self.config.feature_timeout:
            raise CommandError('no tool in view: the object detector reports no features; '
                               'place a tool (scripts/place.sh KNIFE)')
        if self.joints.value is None or now - self.joints.at > self.config.joint_timeout:
            raise CommandError('no joint states from the robot')
        return self.features.value, self.joints.value

    def _step(self, now: float, joints) -> list:
        self.last_step_at = now
        started = time.perf_counter()  # a measurement of the network's cost, not a rule's clock
        setpoint = self.live.advance(self.execution, joints)
        net_step_ms = (time.perf_counter() - started) * 1e3
        return [Setpoint(tuple(float(v) for v in setpoint)),
                Status('executing', self.execution.text, {
                    'words': self.execution.command.text, 'step': self.execution.step,
                    'steps': self.execution.steps, 'net_step_ms': round(net_step_ms, 3)})]

    def _finish(self) -> list:
        execution, self.execution = self.execution, None
        summary = self.live.finish(execution, self.joints.value)
        return [Grasp('release'),
                Setpoint(tuple(float(v) for v in self.live.home)),  # the next command starts where the data did
                Words(summary['words_out']),
                Status('done', execution.text, {'words': execution.command.text, **summary})]
