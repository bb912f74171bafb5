"""Minimum-jerk interpolation, the profile the iCub's controllers follow (Flash and Hogan 1985)."""
from __future__ import annotations

import numpy as np


def min_jerk(s):
    """Normalised minimum-jerk position for phase s in [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


class MinJerkTrajectory:
    """From `start` to `goal` (arrays) in `duration` seconds, beginning at time `t0`."""

    def __init__(self, start, goal, duration: float, t0: float):
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        self.duration = max(float(duration), 0.0)
        self.t0 = float(t0)

    def sample(self, t: float) -> np.ndarray:
        if self.duration == 0.0:
            return self.goal.copy()
        return self.start + (self.goal - self.start) * min_jerk((t - self.t0) / self.duration)

    def finished(self, t: float) -> bool:
        return t >= self.t0 + self.duration
