"""What a recorded command did, recomputed from the file alone. Pure: no rclpy.

The executed trajectory is the arm joints the network read at each of its 12 steps and once
more at the end (docs/live_graph.md): 13 of the recorded joint states. Which 13 is found in
the file: each `done` status lists the rows it used (`executed_rad`, rounded to 1e-5 rad),
and every one of them must be a recorded joint state, in the order they were read. The trajectory is then taken from the
recorded messages themselves (full precision) and its DTW to the trained trajectories
(grounding_lab's dtw, the definition the node uses) recomputed: equal to the `done` figures
only if the recording holds exactly what the robot sent the network.
(Locating by stamps alone is not enough: on a loaded machine the network may read a joint
state one or two periods older than the set-point's stamp suggests.)
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from .episode_reader import Episode, EpisodeError

ARM_COMMAND, JOINTS, STATUS = '/icub/right_arm/command', '/icub/joint_states', '/grounding/status'


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _dtw():
    from grounding_lab import dtw  # the live node's own DTW (imported late: dtaidistance is slow to load)
    return dtw


@dataclass
class RecordedCommand:
    command: str
    statuses: list[dict]          # every status of the command, in recorded order
    executed_rad: np.ndarray      # (13, 7) rebuilt from the recorded joint states
    joint_stamps_ns: list[int]    # the stamp of each row's joint state

    @property
    def done(self) -> dict:
        return next(s for s in self.statuses if s['state'] == 'done')

    def dtw_to(self, references: dict) -> dict[str, float]:
        dtw = _dtw()
        return {name: dtw.distance(self.executed_rad, np.asarray(q, dtype=float)) for name, q in references.items()}


def statuses(episode: Episode) -> list[dict]:
    out = []
    for _message, msg in episode.decoded([STATUS]):
        try:
            out.append(json.loads(msg.data))
        except ValueError:
            continue
    return out


def recorded_command(episode: Episode, command: str, arm_joints, tolerance: float = 6e-6) -> RecordedCommand:
    """The last `done` run of `command` in the file; EpisodeError if the file lacks it or a
    row the network used is not among the recorded joint states."""
    mine = [s for s in statuses(episode) if s.get('command') == command]
    starts = [i for i, s in enumerate(mine) if s['state'] == 'accepted']
    if not starts or not any(s['state'] == 'done' for s in mine[starts[-1]:]):
        raise EpisodeError(f'{episode.path}: no accepted and done run of {command!r} recorded')
    mine = mine[starts[-1]:]
    mine = mine[:next(i for i, s in enumerate(mine) if s['state'] == 'done') + 1]
    reported = np.asarray(mine[-1]['executed_rad'], dtype=float)

    joints = []
    for _, msg in episode.decoded([JOINTS]):
        position = dict(zip(msg.name, msg.position))
        if all(name in position for name in arm_joints):
            joints.append((_stamp_ns(msg.header), [position[name] for name in arm_joints]))
    if not joints:
        raise EpisodeError(f'{episode.path}: no {JOINTS} with the arm joints recorded')
    stamps = np.array([t for t, _ in joints], dtype=np.int64)
    arm = np.array([q for _, q in joints], dtype=float)
    by_stamp = mine[-1].get('executed_stamps_ns')
    if by_stamp is not None and len(by_stamp) == len(reported):
        return _rows_by_stamp(episode, command, mine, reported, by_stamp, stamps, arm, tolerance)
    # An older file, whose done status names no stamps: each row is the first recorded state
    # that equals it to the status's rounding (near-equal states of a still arm can stand in).
    rows, chosen, after = [], [], -1
    for k, row in enumerate(reported):
        # In order: each row is read no earlier than the previous one.
        candidates = np.flatnonzero((np.abs(arm - row).max(axis=1) <= tolerance) & (np.arange(len(arm)) >= after))
        if candidates.size == 0:
            raise EpisodeError(f'{episode.path}: row {k} of the executed trajectory of {command!r} is not '
                               'among the recorded joint states (a joint state the network read was not recorded)')
        after = int(candidates[0])
        chosen.append(after)
        rows.append(arm[after])
    return RecordedCommand(command, mine, np.array(rows), [int(stamps[i]) for i in chosen])


def _rows_by_stamp(episode, command, mine, reported, by_stamp, stamps, arm, tolerance) -> RecordedCommand:
    """The rows the network read, found by the stamps its done status names."""
    first_with = {}
    for i, stamp in enumerate(stamps.tolist()):
        first_with.setdefault(stamp, i)
    chosen = []
    for k, stamp in enumerate(by_stamp):
        i = first_with.get(int(stamp))
        if i is None:
            raise EpisodeError(f'{episode.path}: row {k} of the executed trajectory of {command!r} was read from '
                               f'the joint state stamped {int(stamp) * 1e-9:.6f} s, which was not recorded')
        if np.abs(arm[i] - reported[k]).max() > tolerance:
            raise EpisodeError(f'{episode.path}: row {k} of the executed trajectory of {command!r} differs from '
                               f'the recorded joint state stamped {int(stamp) * 1e-9:.6f} s')
        chosen.append(i)
    return RecordedCommand(command, mine, arm[chosen], [int(stamps[i]) for i in chosen])
