"""Recent joint angles by time stamp, so a frame is measured with the pose it was taken in."""
from __future__ import annotations

import bisect
import math
from collections import deque


class JointHistory:
    """Keeps the last `capacity` (stamp_s, {name: angle}) samples of the named joints."""

    def __init__(self, names, capacity: int = 400):
        self.names = tuple(names)
        self._stamps: deque[float] = deque(maxlen=capacity)
        self._angles: deque[dict[str, float]] = deque(maxlen=capacity)

    def refusal(self, names, positions) -> str | None:
        """Why a JointState cannot be recorded (the text a node warns with), or None."""
        if len(names) != len(positions):
            return f'{len(names)} names but {len(positions)} positions'
        mine = [float(p) for n, p in zip(names, positions) if n in self.names]
        if not mine:
            return f'none of the joints {", ".join(self.names)}'
        if not all(math.isfinite(v) for v in mine):
            return 'non-finite positions'
        return None

    def add(self, stamp_s: float, names, positions) -> bool:
        """Record the joints of interest from one JointState; False if refusal() has a reason."""
        if self.refusal(names, positions) is not None:
            return False
        angles = {n: float(p) for n, p in zip(names, positions) if n in self.names}
        if self._stamps and stamp_s < self._stamps[-1]:
            self._stamps.clear()  # time went backwards (a restarted bridge): start over
            self._angles.clear()
        self._stamps.append(stamp_s)
        self._angles.append(angles)
        return True

    def __len__(self) -> int:
        return len(self._stamps)

    def latest(self) -> dict[str, float] | None:
        return dict(self._angles[-1]) if self._angles else None

    def at(self, stamp_s: float) -> dict[str, float] | None:
        """The sample nearest in time to stamp_s (the latest if stamp_s is 0, i.e. unstamped)."""
        if not self._stamps:
            return None
        if stamp_s <= 0.0:
            return self.latest()
        stamps = list(self._stamps)
        i = bisect.bisect_left(stamps, stamp_s)
        candidates = [k for k in (i - 1, i) if 0 <= k < len(stamps)]
        best = min(candidates, key=lambda k: abs(stamps[k] - stamp_s))
        return dict(self._angles[best])
