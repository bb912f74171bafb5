"""The head tracker's control law (no rclpy): when to move the neck, and where to.

The neck moves in discrete gaze shifts, each a minimum-jerk segment of `move_duration` that
the bridge (like iKinGazeCtrl on the iCub, ~0.75 s) executes from rest to rest; the tracker
sends the goal of one shift and waits for it to end before it looks again. So velocity is
bounded (a shift covers at most `max_step` per joint: peak speed 1.875 max_step /
move_duration), there is no velocity jump and no feedback on a moving image, hence no
oscillation. Measurements from frames taken before the shift ended are ignored.

It holds still when the target is within `deadband_px` of the image centre, and when no
target came for `lost_timeout` seconds (lost): it never moves without a fresh target.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from .gaze import PITCH, YAW


class TrackState(enum.Enum):
    WAITING = 'waiting'    # no target seen yet
    MOVING = 'moving'      # a gaze shift is under way
    CENTRED = 'centred'    # target within the deadband: holding still
    LOST = 'lost'          # no target for lost_timeout: holding still


@dataclass(frozen=True)
class TrackerParams:
    centre: tuple[float, float] = (160.0, 120.0)
    deadband_px: float = 4.0
    move_duration: float = 0.75
    max_step: float = 0.6            # rad per joint per gaze shift (peak 1.5 rad/s in 0.75 s)
    min_step: float = 0.002          # rad: smaller corrections are not worth a shift
    lost_timeout: float = 1.0


@dataclass(frozen=True)
class Decision:
    command: dict | None     # neck goal {neck_pitch, neck_yaw} to send, or None: hold
    note: str = ''           # why (for the log), empty when nothing noteworthy


class TargetError(ValueError):
    """A target the tracker cannot use (NaN or infinite coordinates)."""


class HeadTracker:
    """Decides gaze shifts from targets; `solve(neck, pixel, centre)` gives the goal angles."""

    def __init__(self, solve, limits: dict[str, tuple[float, float]],
                 params: TrackerParams = TrackerParams()):
        self.solve = solve
        self.limits = limits
        self.params = params
        self.state = TrackState.WAITING
        self.busy_until = -math.inf
        self.last_seen = -math.inf
        self.goal: dict | None = None

    def on_target(self, now: float, stamp: float, u: float, v: float, neck: dict) -> Decision:
        """A target (pixel u, v) from a frame taken at `stamp` with the neck at `neck`."""
        if not (math.isfinite(u) and math.isfinite(v)):
            raise TargetError(f'target ({u}, {v}) is not finite')
        self.last_seen = now
        if now < self.busy_until or (stamp > 0 and stamp < self.busy_until):
            return Decision(None)  # moving, or a frame from before the shift ended
        error = math.hypot(u - self.params.centre[0], v - self.params.centre[1])
        if error <= self.params.deadband_px:
            return self._hold(TrackState.CENTRED, f'target centred ({error:.1f} px off)')
        goal = self.bounded(neck, self.solve(neck, (u, v), self.params.centre))
        if max(abs(goal[j] - neck.get(j, 0.0)) for j in (PITCH, YAW)) < self.params.min_step:
            return self._hold(TrackState.CENTRED, f'target {error:.1f} px off, within a minimal step')
        self.busy_until = now + self.params.move_duration
        self.goal = goal
        note = '' if self.state is TrackState.MOVING else f'tracking: target {error:.0f} px off centre'
        self.state = TrackState.MOVING
        return Decision(goal, note)

    def tick(self, now: float) -> Decision:
        """Called periodically: notices a lost target."""
        if self.state is not TrackState.LOST and self.state is not TrackState.WAITING and (
                now - self.last_seen > self.params.lost_timeout and now >= self.busy_until):
            return self._hold(TrackState.LOST, f'target lost for {now - self.last_seen:.1f} s: holding still')
        return Decision(None)

    def _hold(self, state: TrackState, note: str) -> Decision:
        changed = state is not self.state
        self.state = state
        return Decision(None, note if changed else '')

    def bounded(self, neck: dict, goal: dict) -> dict:
        """The goal moved at most max_step from `neck` per joint, inside the joint limits."""
        out = {}
        for joint in (PITCH, YAW):
            start = neck.get(joint, 0.0)
            step = min(max(goal[joint] - start, -self.params.max_step), self.params.max_step)
            lower, upper = self.limits.get(joint, (-math.inf, math.inf))
            out[joint] = min(max(start + step, lower), upper)
        return out
