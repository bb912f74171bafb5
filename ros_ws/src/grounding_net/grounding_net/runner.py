"""The grounding node's rules, without ROS: accept a command, step it, finish or abort it.

CommandRunner is handed the time (seconds on one monotonic clock) and the inputs (joint
states, features, scene changes, command strings, ticks) and answers with the effects the
node must publish, in order: statuses, set-points, grasps and words. Everything the robot is
told, and everything the user is told about it, is decided here, so the rules are unit-tested
without a graph (tests/live/test_runner.py) and the node only wires topics to it.

Faults end a command honestly (docs/reliability.md). An in-flight command ends `aborted`, with
the reason, never `done`, and no further set-point goes out, when
  - no joint state has been heard for joint_timeout (the robot died or the link broke);
  - the robot restarted: a joint-state stamp earlier than the last one (a restarted bridge's
    physics time starts again at 0), or the joint-state stream's DDS publication sequence
    number going back (a new publisher: a restarted bridge, whatever its clock);
  - a joint state carries a non-finite position.
The next command is accepted once the robot is heard again ('ready' says so).
A command is latched only with features of the current scene: a placement heard on
sim/object starts a new scene, and a command waits (bounded by scene_timeout) until the
detector has settled on it (SceneWatch), else it is rejected "tool not yet recognised".
Under a flood, at most answer_burst commands are answered at once and answer_rate a second
after that; the rest are counted, not parsed, and a `dropped` status says how many.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .live import Execution, LiveNetwork
from .verbal_command import VerbalCommandError, parse_command

ECHO_LIMIT = 80  # characters of a command echoed back; the rest is counted, not repeated
STALL_S = 0.2    # s between two ticks (called every 20 ms) that means the caller was stalled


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
    # After a scene change, features that differ from the last scene's count as the new
    # scene's once settle_count messages in a row, over settle_time, agree: while the head
    # turns to a new tool, the detector can see part of it as another tool for a few frames
    # (a partly seen SAW read as a small dumbbell was latched in a test). Features equal to the last scene's
    # may still come from frames taken before the change (a busy detector works through its
    # queue), so they count only when heard same_scene_settle after the change (a 1.5 s wait
    # sufficed in 48 of 48 probes). A command waits at most scene_timeout for that
    # (a loaded machine's camera pipeline was seen 7 s behind a placement).
    settle_count: int = 3
    settle_time: float = 1.0        # s
    same_scene_settle: float = 1.5  # s
    # Where the detector says which frame it saw a tool in (its target's stamp, heard just
    # before the features of that frame), a tool's features count only from frames stamped
    # frame_margin after the change: the bridge may apply a placement a little after the
    # network hears it.
    frame_margin: float = 0.3       # s
    scene_timeout: float = 10.0     # s
    # Flood policy: a token bucket of answers; commands beyond it are counted, not answered.
    answer_rate: float = 100.0      # answers per second, sustained
    answer_burst: int = 100         # answers at once
    dropped_report_period: float = 1.0  # s between two `dropped` statuses


@dataclass(frozen=True)
class Status:
    state: str                     # ready / accepted / executing / done / rejected / aborted / dropped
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


class InputError(ValueError):
    """A refused input (the text says why); `effects` are what the refusal causes (an abort)."""

    def __init__(self, reason: str, effects=()):
        super().__init__(reason)
        self.effects = list(effects)


def echo(text) -> str:
    """A command as echoed in a status: at most ECHO_LIMIT characters, and the length beyond."""
    text = '' if text is None else str(text)
    if len(text) <= ECHO_LIMIT:
        return text
    return f'{text[:ECHO_LIMIT]}... ({len(text)} characters)'


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return a.shape == b.shape and bool(np.array_equal(a, b))


class SceneWatch:
    """Whether the latest features belong to the current scene (the rule in RunnerConfig)."""

    def __init__(self, config: RunnerConfig):
        self.config = config
        self.changed_at: float | None = None   # None: settled
        self.before = None                     # the features of the scene before the change
        self.run_value = None                  # the features heard since the change ...
        self.run_length = 0                    # ... this many times in a row ...
        self.run_since = 0.0                   # ... since then
        self.frame_stamp: float | None = None  # s, of the latest frame the detector found a blob in
        self.heard = self.from_before = 0      # features since the change; of them, from older frames
        self.short_by = 0.0                    # s, the last older frame short of change + frame_margin

    @property
    def settled(self) -> bool:
        return self.changed_at is None

    def on_change(self, now: float, current_features) -> None:
        if self.settled:  # a second change before settling keeps the first scene's features
            self.before = current_features
        self.changed_at, self.run_value, self.run_length = now, None, 0
        self.heard = self.from_before = 0

    def on_features(self, now: float, value) -> None:
        if self.settled:
            return
        self.heard += 1
        if value is not None and self.frame_stamp is not None and (
                self.frame_stamp < self.changed_at + self.config.frame_margin):
            self.from_before += 1
            self.short_by = self.changed_at + self.config.frame_margin - self.frame_stamp
            return  # the detector is still on frames taken before the change (a lagging detector)
        if self.run_length and _same(value, self.run_value):
            self.run_length += 1
        else:
            self.run_value, self.run_length, self.run_since = value, 1, now
        stable = self.run_length >= self.config.settle_count and now - self.run_since >= self.config.settle_time
        if stable and (not _same(value, self.before) or now - self.changed_at >= self.config.same_scene_settle):
            self.changed_at = None

    def unsettled_because(self) -> str:
        """What the detector's features since the change were, for a command refused waiting."""
        if not self.heard:
            return 'no features heard since the change'
        text = f'{self.heard} feature{"" if self.heard == 1 else "s"} heard since the change'
        if self.from_before:
            text += (f', {self.from_before} of them from frames taken before it (the last of those'
                     f' {self.short_by:.2f} s short of the change + frame_margin)')
        return text + f', the last {self.run_length} alike (settle_count {self.config.settle_count})'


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
        self.joint_sequence: int | None = None
        self.scene = SceneWatch(config)
        self.pending: tuple[float, str] | None = None   # (since, text): waits for the scene
        self.answer_tokens = float(config.answer_burst)
        self.tokens_at: float | None = None
        self.dropped = 0            # commands not answered since the last `dropped` status
        self.dropped_total = 0
        self.dropped_reported_at = -math.inf
        self.last_tick_at = -math.inf

    def swap(self, live: LiveNetwork) -> None:
        """Run the next command on `live` (checked by swap.py to fit this runner's joints and
        features). The command in flight finishes on its own (its Execution holds it); one
        waiting for the scene is parsed again, by the new one, when it starts."""
        self.live = live

    # --- inputs ------------------------------------------------------------------------
    def on_joint_state(self, now: float, names, positions, stamp_ns: int, sequence: int | None = None) -> list:
        """A joint state; the first one heard, and the first after the robot was lost or
        restarted, makes the runner 'ready'. Raises InputError (a ValueError naming the
        problem) for a message that lacks the arm joints or is not finite; a non-finite one
        also aborts the command in flight (the error's effects). `sequence`: the stream's DDS
        publication sequence number, where the middleware gives one."""
        index = {name: i for i, name in enumerate(names)}
        missing = [n for n in self.joint_names if n not in index]
        if missing:
            raise InputError(f'no {", ".join(missing)} in the joint state')
        if len(positions) != len(names):
            raise InputError(f'{len(names)} names but {len(positions)} positions')
        values = np.asarray(positions, dtype=float)
        if not np.all(np.isfinite(values)):
            bad = [str(n) for n, v in zip(names, values) if not math.isfinite(v)]
            reason = f'non-finite joint positions ({", ".join(bad[:5])}{", ..." if len(bad) > 5 else ""})'
            raise InputError(reason, self._abort(f'the robot sent {reason}'))
        restarted = self._restarted(int(stamp_ns), sequence)
        effects = self._abort(f'the robot restarted: {restarted}') if restarted else []
        lost = self.joints.value is None or now - self.joints.at > self.config.joint_timeout
        self.joints = _Heard(now, np.array([values[index[n]] for n in self.joint_names]))
        self.joint_stamp_ns = int(stamp_ns)
        self.joint_sequence = sequence
        # Clients can wait for 'ready' instead of guessing when the robot is heard.
        effects += [Status('ready', '')] if lost or restarted else []
        # A step is taken on the joint state it reads, as it arrives: the set-point is built on
        # the newest state, a delivery after it was published. (On a free-running tick it was
        # built on whatever state the tick found, 1 to 13 ms old by the phase of the two timers.)
        if self.execution is not None and self._step_due(now):
            effects += self._finish() if self.execution.finished_stepping else self._step(now, self.joints.value)
        return effects

    def on_features(self, now: float, values) -> None:
        """The detector's 16 features, or none (no tool in view). ValueError for a bad message."""
        values = np.asarray(values, dtype=float)
        if values.size == 0:
            self.features = _Heard(now, None)
        elif values.size == self.live.feature_count and np.all(np.isfinite(values)):
            self.features = _Heard(now, np.round(values))
        elif values.size != self.live.feature_count:
            raise InputError(f'features of {values.size} values (expected {self.live.feature_count})')
        else:
            raise InputError(f'features of {values.size} values, not all finite')
        self.scene.on_features(now, self.features.value)

    def on_frame(self, stamp_s: float) -> None:
        """The stamp (graph time) of the frame the detector's next features come from."""
        self.scene.frame_stamp = float(stamp_s)

    def on_scene_change(self, now: float) -> None:
        """A tool was placed or the table cleared (sim/object): the features heard so far
        belong to the scene before."""
        self.scene.on_change(now, self.features.value)

    def on_command(self, now: float, text) -> list:
        """One answer per command, now or (waiting for the scene) later, unless the answer
        budget is spent: then it is counted, and a `dropped` status says how many."""
        if not self._take_answer_token(now):
            self.dropped += 1
            self.dropped_total += 1
            return self._report_dropped(now)
        if self.pending is not None:
            return [Status('rejected', echo(text), {
                'reason': f'busy: "{echo(self.pending[1])}" waits for the object detector to recognise '
                          'the placed tool; send it again when that one is answered'})]
        if self.execution is None and not self.scene.settled:
            try:
                parse_command(text, self.live.action_words, self.live.object_words)
            except VerbalCommandError as err:
                return [Status('rejected', echo(text), {'reason': str(err)})]
            self.pending = (now, text)  # answered by on_tick once the scene settles
            return []
        return self._start(now, text)

    def on_tick(self, now: float) -> list:
        """Called often (every few tens of ms): reports drops, aborts a command whose robot
        went silent, answers a command that waited for the scene. (Steps, and the finish after
        the last one, come with the joint states: on_joint_state.)"""
        effects = self._report_dropped(now)
        # A tick long after the last one means this process was stalled (a loaded machine):
        # the joint states that came meanwhile wait in its queue, behind this tick, so it
        # cannot judge the robot silent; the next tick, after them, can.
        stalled = now - self.last_tick_at > STALL_S
        self.last_tick_at = now
        if self.pending is not None:
            return effects + self._serve_pending(now)
        if self.execution is None:
            return effects
        silent = now - self.joints.at
        if silent > self.config.joint_timeout and not stalled:
            return effects + self._abort(f'no joint states for {silent:.2f} s '
                                         f'(joint_timeout {self.config.joint_timeout:g} s)')
        return effects

    # --- rules -------------------------------------------------------------------------
    def _restarted(self, stamp_ns: int, sequence: int | None) -> str:
        """Why this joint state comes from a restarted robot, or '' (the module docstring)."""
        if self.joints.value is None:
            return ''
        if stamp_ns < self.joint_stamp_ns:
            return (f'joint-state stamps went back from {self.joint_stamp_ns * 1e-9:.3f} s '
                    f'to {stamp_ns * 1e-9:.3f} s')
        if sequence is not None and self.joint_sequence is not None and sequence < self.joint_sequence:
            return f'a new joint-state publisher (sequence number {self.joint_sequence}, then {sequence})'
        return ''

    def _step_due(self, now: float) -> bool:
        waited = now - self.last_step_at
        if waited < self.config.step_period:
            return False
        error = np.max(np.abs(self.joints.value - self.execution.setpoints[-1]))
        return error <= self.config.reach_tolerance or waited >= self.config.step_timeout

    def _check_ready(self, now: float):
        if self.execution is not None:
            raise VerbalCommandError(f'busy: executing "{self.execution.command.text}" (step '
                               f'{self.execution.step} of {self.execution.steps}); send it again when done')
        if self.features.value is None or now - self.features.at > self.config.feature_timeout:
            raise VerbalCommandError('no tool in view: the object detector reports no features; '
                               'place a tool (scripts/place.sh KNIFE)')
        if self.joints.value is None or now - self.joints.at > self.config.joint_timeout:
            raise VerbalCommandError('no joint states from the robot')
        return self.features.value, self.joints.value

    def _start(self, now: float, text) -> list:
        try:
            command = parse_command(text, self.live.action_words, self.live.object_words)
            features, joints = self._check_ready(now)
        except VerbalCommandError as err:
            return [Status('rejected', echo(text), {'reason': str(err)})]
        self.execution = self.live.start(command, features, echo(text))
        accepted = Status('accepted', self.execution.text, {
            'words': command.text, 'grip': self.execution.grip, 'steps': self.execution.steps,
            'features': [int(v) for v in features],  # the tool's code it latched, for the record
            'model': self.live.model})
        # The first set-point goes out now, not a period later, and first of all: the accepted
        # status (JSON, a log line) took 1-2 ms to publish, and the grasp a publish to the bridge
        # (0.2-1 ms on two cores, more with more readers), none of which the arm need wait for. The
        # grasp follows within a millisecond, well inside the bridge's control period (10 ms).
        setpoint, executing = self._step(now, joints)
        return [setpoint, Grasp(self.execution.grip), accepted, executing]

    def _serve_pending(self, now: float) -> list:
        since, text = self.pending
        if self.scene.settled:
            self.pending = None
            return self._start(now, text)
        if now - since >= self.config.scene_timeout:
            self.pending = None
            return [Status('rejected', echo(text), {
                'reason': 'tool not yet recognised: the scene changed and the object detector has not '
                          f'settled on it within {self.config.scene_timeout:g} s',
                'scene': self.scene.unsettled_because()})]
        return []

    def _take_answer_token(self, now: float) -> bool:
        if self.tokens_at is not None:
            refill = max(0.0, now - self.tokens_at) * self.config.answer_rate
            self.answer_tokens = min(float(self.config.answer_burst), self.answer_tokens + refill)
        self.tokens_at = now
        if self.answer_tokens < 1.0:
            return False
        self.answer_tokens -= 1.0
        return True

    def _report_dropped(self, now: float) -> list:
        if not self.dropped or now - self.dropped_reported_at < self.config.dropped_report_period:
            return []
        count, self.dropped = self.dropped, 0
        self.dropped_reported_at = now
        return [Status('dropped', '', {
            'dropped': count, 'dropped_total': self.dropped_total,
            'reason': f'{count} commands not answered: more than {self.config.answer_rate:g} a second '
                      f'(burst {self.config.answer_burst}) arrived'})]

    def _abort(self, reason: str) -> list:
        """End the command in flight, if any, with `aborted` and no further set-point."""
        if self.execution is None:
            return []
        execution, self.execution = self.execution, None
        return [Status('aborted', execution.text, {
            'words': execution.command.text, 'reason': reason,
            'step': execution.step, 'steps': execution.steps, 'model': execution.network.model})]

    def _step(self, now: float, joints) -> list:
        self.last_step_at = now
        started = time.perf_counter()  # a measurement of the network's cost, not a rule's clock
        setpoint = self.execution.network.advance(self.execution, joints)
        self.execution.measured_stamps_ns.append(self.joint_stamp_ns)  # `joints` is the newest state's
        net_step_ms = (time.perf_counter() - started) * 1e3
        return [Setpoint(tuple(float(v) for v in setpoint)),
                Status('executing', self.execution.text, {
                    'words': self.execution.command.text, 'step': self.execution.step,
                    'steps': self.execution.steps, 'net_step_ms': round(net_step_ms, 3),
                    'model': self.execution.network.model})]

    def _finish(self) -> list:
        execution, self.execution = self.execution, None
        network = execution.network
        summary = network.finish(execution, self.joints.value)
        execution.measured_stamps_ns.append(self.joint_stamp_ns)
        # Which joint state each executed row was read from, by its stamp: a recording then
        # gives back exactly the rows the network used (the rounded values alone can match
        # several near-equal states of an arm at rest).
        summary['executed_stamps_ns'] = list(execution.measured_stamps_ns)
        return [Grasp('release'),
                Setpoint(tuple(float(v) for v in network.home)),  # the next command starts where the data did
                Words(summary['words_out']),
                Status('done', execution.text, {'words': execution.command.text, **summary, 'model': network.model})]
