"""What the page draws, computed from the graph's messages (plain values in, JSON-ready out).

No rclpy here: the node passes names, positions and decoded JSON, so each view is tested
without a graph.
"""
from __future__ import annotations

import json
import math
from collections import deque
from pathlib import Path

import cv2
import numpy as np

from icub_sim.robot import ARM_JOINTS

from .protocol import finite_number

HEAD_JOINTS = ('neck_pitch', 'neck_yaw')  # the two the head tracker commands
PLOTTED_JOINTS = ARM_JOINTS + HEAD_JOINTS
MAX_OUTLINE_POINTS = 400
# A lesson's progress: the field counted so far and the field it counts to, per state.
PROGRESS_FIELDS = {'demonstrating': ('step', 'steps'), 'learning': ('epochs', 'max_epochs')}
STATUS_FIELDS = ('state', 'command', 'stamp', 'words', 'grip', 'step', 'steps', 'reason',
                 'nearest_action', 'dtw_to_nearest', 'words_out')


class RateGate:
    """Lets events through at `rate` a second on average at most (the caller hands it the time).

    Paced by when the next one is due rather than by the gap to the last one: a 10 Hz camera
    through an 8 Hz gate then gives 8 a second, not every other frame (5).
    """

    def __init__(self, rate: float):
        self.period = 1.0 / rate
        self._next = -math.inf

    def due(self, now: float) -> bool:
        if now < self._next:
            return False
        # Late by less than a period: keep the pace. After a pause it starts again from now,
        # with no burst to make up for the pause.
        self._next = self._next + self.period if now - self._next < self.period else now + self.period
        return True


class PictureOverlays:
    """Pairs each camera picture sent to the page with the detector's result for that frame.

    The detector answers a camera frame with a target (when it sees a tool) and then a
    segmentation, all stamped with the frame's stamp, some tens of milliseconds after the
    frame. A picture is held until its segmentation comes, then released with its overlay
    (outline and target), so the outline drawn over a picture is that picture's own: drawn
    over the next frame, it would point beside a tool that moves or a head that turns. A
    picture whose segmentation has not come within `hold_s` (no detector, or a slow one) goes
    out with an overlay that says so. Stamps are the frames' header stamps, in seconds.
    """

    def __init__(self, hold_s: float = 0.4, keep: int = 8):
        self.hold_s = hold_s
        self.keep = keep
        self._held: dict[float, tuple[float, object]] = {}  # stamp -> (held since, picture)
        self._targets: dict[float, dict] = {}

    def hold(self, stamp: float, picture, now: float) -> None:
        self._held[stamp] = (now, picture)
        self._forget(self._held)

    def target(self, stamp: float, target: dict) -> None:
        if stamp in self._held:  # a frame the page gets: only those need one
            self._targets[stamp] = target
            self._forget(self._targets)

    def wanted(self, stamp: float) -> bool:
        """Whether a segmentation of this stamp is needed (its picture is held)."""
        return stamp in self._held

    def segmented(self, stamp: float, outline: dict) -> tuple[object, dict] | None:
        """(picture, overlay) for the held picture of this stamp, or None. Pictures held from
        before it are dropped: the page has a newer one."""
        if stamp not in self._held:
            return None
        _, picture = self._held.pop(stamp)
        overlay = {'type': 'overlay', 'known': True, **outline, 'target': self._targets.pop(stamp, None)}
        for older in [t for t in self._held if t < stamp]:
            del self._held[older]
        for older in [t for t in self._targets if t < stamp]:
            del self._targets[older]
        return picture, overlay

    def expired(self, now: float) -> list[tuple[object, dict]]:
        """The held pictures whose segmentation is overdue, oldest first, each with an overlay
        that says no outline is known for it."""
        late = sorted(t for t, (since, _) in self._held.items() if now - since > self.hold_s)
        released = [(self._held.pop(t)[1], {'type': 'overlay', 'known': False}) for t in late]
        for t in late:
            self._targets.pop(t, None)
        return released

    def _forget(self, store: dict) -> None:
        while len(store) > self.keep:
            del store[min(store)]


class JointSampler:
    """Measured and commanded angles of the plotted joints, sampled at `rate` Hz.

    Joint states come at 100 Hz; a plot needs far fewer points, and every row is sent to
    every tab. A row is [t, 9 measured, 9 commanded] (None where nothing was heard yet).
    """

    def __init__(self, rate: float, window_s: float, joints=PLOTTED_JOINTS):
        self.joints = tuple(joints)
        self.period = 1.0 / rate
        self.commanded = {name: None for name in self.joints}
        self.window = deque(maxlen=max(1, int(math.ceil(rate * window_s))))
        self._last_t = -math.inf

    def command(self, names, positions) -> None:
        for name, value in zip(names, positions):
            if name in self.commanded and math.isfinite(value):
                self.commanded[name] = round(float(value), 4)

    def measure(self, t: float, names, positions) -> list | None:
        """The new row, or None when it is too soon after the last one (or joints are missing)."""
        if t < self._last_t:  # the clock went back (a restarted simulation): a new plot
            self.window.clear()
        elif t - self._last_t < self.period * 0.999:
            return None
        index = {name: i for i, name in enumerate(names)}
        if len(positions) != len(names) or not all(name in index for name in self.joints):
            return None
        self._last_t = t
        measured = [round(float(positions[index[name]]), 4) for name in self.joints]
        row = [round(t, 3), *measured, *(self.commanded[name] for name in self.joints)]
        self.window.append(row)
        return row


def blob_outline(segmented_rgb: np.ndarray) -> list[list[int]]:
    """The outline of the largest blob in the detector's segmented image (tool on black)."""
    # Any channel lit: OR of the three planes. numpy's max over the short last axis took
    # ~15% of the node's samples (py-spy); the OR is a few passes over contiguous bytes.
    mask = segmented_rgb[..., 0] | segmented_rgb[..., 1] | segmented_rgb[..., 2]
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return []
    largest = max(contours, key=cv2.contourArea)
    points = cv2.approxPolyDP(largest, 0.7, True).reshape(-1, 2)
    if len(points) > MAX_OUTLINE_POINTS:
        points = points[np.linspace(0, len(points) - 1, MAX_OUTLINE_POINTS).astype(int)]
    return points.tolist()


def detector_view(summary: dict) -> dict:
    """The detector's status as the page's caption: colour, size and shape as words."""
    view = {'type': 'detector', 'status': summary.get('status', '?')}
    for key in ('colour', 'size', 'shape', 'reason', 'area_cm2'):
        if key in summary:
            view[key] = summary[key]
    words = [summary[k] for k in ('size', 'colour', 'shape') if summary.get(k)]
    view['words'] = ' '.join(words) if words else view['status'].replace('_', ' ')
    return view


class StatusLog:
    """The recent /grounding/status messages, compact (no trajectories), newest last."""

    def __init__(self, keep: int = 40):
        self.entries = deque(maxlen=keep)

    def add(self, status: dict) -> dict:
        entry = {k: status[k] for k in STATUS_FIELDS if k in status}
        entry['line'] = status_line(status)   # worded once, here: the page shows it as it is
        self.entries.append(entry)
        return entry

    def view(self) -> dict:
        return {'type': 'status', 'log': list(self.entries)}


def status_line(status: dict) -> str:
    """One line for a status, as the page and say.sh word it."""
    state = status.get('state')
    if state == 'executing':
        return f'executing {status.get("step")} of {status.get("steps")}'
    if state == 'done':
        return f'done \u2192 {status.get("nearest_action")}'
    if state == 'rejected':
        return f'rejected: {status.get("reason", "")}'
    if state == 'accepted' and 'grip' in status:
        return f'accepted ({status["grip"]} grip)'
    return str(state)


def load_trained(dataset_path) -> dict[str, list]:
    """The trained trajectory of each action (stage 2 sequences, 13 rows of 7 angles)."""
    data = json.loads(Path(dataset_path).read_text())
    return {s['action']: s['joints_rad'] for s in data['sequences'] if s['stage'] == 2}


def trajectory_view(status: dict, trained: dict[str, list]) -> dict | None:
    """The executed trajectory of a `done` status against the trained one of its nearest
    action, as the demo's picture shows it; None for other states or a status without rows."""
    executed = status.get('executed_rad')
    if status.get('state') != 'done' or not executed:
        return None
    nearest = status.get('nearest_action')
    return {'type': 'trajectory', 'command': status.get('command', ''), 'nearest_action': nearest,
            'dtw_to_nearest': status.get('dtw_to_nearest'), 'joints': list(ARM_JOINTS),
            'executed': executed, 'trained': trained.get(nearest)}


class LessonView:
    """The latest /grounding/teaching status as the page's lesson panel draws it: one line,
    and the progress of the demonstration (steps) or of the learning (epochs).

    word_teacher names the command ("TAP HAMMER") only in a lesson's first status and its
    last: the view keeps the latest lesson's, so each step's line can name it too (one lesson
    runs at a time).
    """

    def __init__(self):
        self.lesson: tuple[object, str] | None = None  # (word, command)

    def view(self, status: dict) -> dict:
        if isinstance(status.get('command'), str):
            self.lesson = (status.get('word'), status['command'])
        return {'type': 'lesson', 'state': str(status.get('state')), 'line': self.line(status),
                'progress': lesson_progress(status)}

    def line(self, status: dict) -> str:
        state, word = status.get('state'), status.get('word')
        command = status.get('command') or (self.lesson[1] if self.lesson and self.lesson[0] == word else word)
        if state == 'demonstrating':
            return f'demonstrating {command}: step {status.get("step")} of {status.get("steps")}'
        if state == 'learning':
            eta = status.get('eta_s')
            left = f' (about {round(eta)} s left)' if finite_number(eta) else ''
            return f'learning {status.get("epochs")} of at most {status.get("max_epochs")} epochs{left}'
        if state == 'taught':
            return f'taught {command} (model {status.get("model")})'
        if state == 'undone':
            taught = status.get('taught')
            words = ', '.join(map(str, taught)) if isinstance(taught, list) and taught else 'none'
            return f'undone the last lesson (taught words: {words}; model {status.get("model")})'
        if state in ('refused', 'failed'):
            return f'{state}: {status.get("reason", "")}'
        return str(state)


def lesson_progress(status: dict) -> dict | None:
    """{'value', 'max'} of a demonstrating or learning status with sound numbers, else None."""
    fields = PROGRESS_FIELDS.get(status.get('state'))
    if fields is None:
        return None
    done, total = status.get(fields[0]), status.get(fields[1])
    if not (finite_number(done) and finite_number(total) and total > 0):
        return None
    return {'value': min(max(done, 0), total), 'max': total}
