"""When each recorded message goes out again. Pure: times in, times out.

A message recorded `dt` after the first one is due `dt / rate` after replay starts, so the
gaps between messages (and with them what the detector, the tracker and the viewer see) are
the recorded ones. With --loop, each pass starts one mean message gap after the previous
pass's last message, not on top of it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ReplayTiming:
    rate: float = 1.0
    loop: bool = False

    def __post_init__(self):
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ValueError(f'rate must be a positive number, got {self.rate}')

    def due(self, log_time_ns: int, first_ns: int, pass_index: int = 0, pass_length_ns: int = 0) -> float:
        """Seconds after the replay's start at which this message is due."""
        return ((log_time_ns - first_ns) + pass_index * pass_length_ns) * 1e-9 / self.rate


def pass_length_ns(start_ns: int, end_ns: int, count: int) -> int:
    """One pass of a loop: the recording's span plus one mean gap between its messages."""
    span = max(0, end_ns - start_ns)
    return span + (span // max(1, count - 1) if count > 1 else 100_000_000)


def parse_offered_qos(yaml_text: str) -> tuple[bool, bool]:
    """(reliable, transient_local) of the first profile in rosbag2's offered_qos_profiles;
    (True, False) when there is none, the system default."""
    reliable, transient = True, False
    for line in yaml_text.splitlines():
        key, _, value = line.strip().lstrip('- ').partition(':')
        value = value.strip()
        if key == 'reliability':
            reliable = value not in ('best_effort', '2')
        elif key == 'durability':
            transient = value in ('transient_local', '1')
        elif line.startswith('- ') and key != 'history' and (reliable, transient) != (True, False):
            break
    return reliable, transient
