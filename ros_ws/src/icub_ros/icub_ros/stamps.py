"""builtin_interfaces/Time <-> seconds, the one pair every node uses."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time


def stamp_from_seconds(seconds: float) -> Time:
    whole = math.floor(seconds)
    return Time(sec=int(whole), nanosec=min(int(round((seconds - whole) * 1e9)), 999_999_999))


def stamp_seconds(stamp) -> float:
    """A message header stamp (sec, nanosec) in seconds."""
    return stamp.sec + stamp.nanosec * 1e-9
