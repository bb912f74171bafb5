"""The one rule for "the detector has settled on the placed tool". Pure: no rclpy.

It is the network's own rule (grounding_net.runner.SceneWatch, with RunnerConfig's settle_count,
settle_time and same_scene_settle), fed what the detector says after the placement, so a client
that waited for it hands the network a command it can latch at once. On top, the features it
settles on must be the placed tool's (none, for NONE): a tool under the hand or out of the
camera's view settles on something else, and the watch then goes on until its caller's timeout
and says so.
"""
from __future__ import annotations

import numpy as np

from grounding_net.runner import RunnerConfig, SceneWatch

ANY_TOOL = 'any tool'   # expected: some tool's features, whichever (a tool the lexicon does not know here)
NO_TOOL = 'NONE'


def features_value(values) -> np.ndarray | None:
    """The detector's features as the network takes them: rounded, or None for no tool."""
    values = np.asarray(values, dtype=float)
    return None if values.size == 0 else np.round(values)


class PlacementWatch:
    def __init__(self, placed_at: float, before, expected, config: RunnerConfig = RunnerConfig()):
        """`before`: the features heard last before the placement (None: none); `expected`:
        the tool's features, None for NONE, or ANY_TOOL."""
        self.expected = expected if expected is None or isinstance(expected, str) else features_value(expected)
        self.scene = SceneWatch(config)
        self.scene.on_change(placed_at, None if before is None else features_value(before))
        self.heard = 0
        self.seen_tool = False      # the placed tool's features heard at least once
        self.elsewhere = False      # the scene settled on something other than the tool ...
        self.settled_on = None      # ... on these features (None: no tool)
        self.done = False

    def matches(self, value) -> bool:
        if isinstance(self.expected, str):
            return value is not None
        if self.expected is None or value is None:
            return self.expected is None and value is None
        return value.shape == self.expected.shape and bool(np.array_equal(value, self.expected))

    def on_features(self, now: float, values) -> bool:
        """One features message heard at `now`; True once settled on the placed tool."""
        if self.done:
            return True
        value = features_value(values)
        self.heard += 1
        self.seen_tool = self.seen_tool or self.matches(value)
        self.scene.on_features(now, value)
        if self.scene.settled:
            if self.matches(value):
                self.done = True
            else:  # settled on something else: watch on for the tool, from this scene
                self.elsewhere, self.settled_on = True, value
                self.scene.on_change(now, value)
        return self.done

    def why_not(self) -> str:
        if self.done:
            return ''
        if not self.heard:
            return 'the object detector said nothing since the placement (is it running?)'
        if self.elsewhere:
            seen = 'no tool' if self.settled_on is None else f'features {[int(v) for v in self.settled_on]}'
            return (f'the object detector settled on {seen}, not the placed tool: it may be under the hand '
                    'or out of the camera\'s view')
        return 'the object detector has not settled: ' + self.scene.unsettled_because()
