"""Throttled warnings: one line per kind of problem per period, so that a stream of bad
messages (a broken camera, a flood of malformed commands) cannot flood a node's log."""
from __future__ import annotations

import time

WARN_PERIOD_S = 5.0


class ThrottledWarnings:
    def __init__(self, logger, period_s: float = WARN_PERIOD_S, clock=time.monotonic):
        # The monotonic clock, not the node's: with sim time a paused /clock must not mute or
        # unmute the log.
        self.logger, self.period_s, self.clock = logger, period_s, clock
        self._last: dict[str, float] = {}

    def warn(self, key: str, text: str) -> bool:
        """Log `text` unless a warning of kind `key` went out less than period_s ago."""
        now = self.clock()
        if now - self._last.get(key, -float('inf')) < self.period_s:
            return False
        self._last[key] = now
        self.logger.warning(text)
        return True
