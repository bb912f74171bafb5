"""Real-time priority for the control path: the bridge and the network, where the system allows it.

Why: on a machine with few cores, whatever else runs (the viewer's browser tab, a build, a test
runner) can hold the core that a command or the bridge's 100 Hz joint-state timer needs when it
wakes. A thread in SCHED_FIFO takes a core from any ordinary thread at once, the way ros2_control
runs its control loop. Measured with the viewer's tab on and off (docs/viewer.md, runs 27 and 28):
with it, none of the graph's three figures moved by more than the benchmark can tell (every 95%
interval inside [0.92, 1.05]); without it, the network's closed loop took 1.72 times as long.

Every thread of the process gets it, DDS's receive and event threads included, after the node
is built; threads made later inherit it from the thread that makes them. Processes the node
starts (the bridge's render workers) leave it again themselves (icub_sim.render_process).
Where it is not permitted (no CAP_SYS_NICE, RLIMIT_RTPRIO 0: an ordinary user by default), the
node runs at normal priority and says so once.

It is the default on one machine (SUGGESTED_PRIORITY, 40, under LOCALHOST discovery;
ICUB_ROS_REALTIME_PRIORITY picks another, 0 turns it off), not across machines (wanted_priority).
It was only asked for until 20 Dec: with it on, a network killed and restarted heard the
detector's features at a trickle. The cause was Fast DDS's 512 KiB shared-memory segment, which a
killed reader could leave with no room in one piece for a camera frame, at any priority
(icub_ros.transport, mended by the graph's profile). What is left is a flood: a real-time node
whose work grows with its input takes the cores first, so ordinary processes beside it (a test's
own flooding publisher) run slower while it lasts (docs/architecture.md).
"""
from __future__ import annotations

import os
from pathlib import Path

PRIORITY_VARIABLE = 'ICUB_ROS_REALTIME_PRIORITY'
RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
# The one to ask for: above every ordinary thread, below the kernel's own real-time threads
# (watchdogs at 99), in the middle of the range.
SUGGESTED_PRIORITY = 40
MIN_PRIORITY, MAX_PRIORITY = 1, 98


class PriorityError(ValueError):
    """ICUB_ROS_REALTIME_PRIORITY holds something other than 0 or a priority in range."""


def wanted_priority() -> int:
    """The priority asked for: ICUB_ROS_REALTIME_PRIORITY when set (0 is none); unset,
    SUGGESTED_PRIORITY for a graph on one machine (LOCALHOST discovery, the scripts' default)
    and none for one across machines: there a real-time bridge's frames, sent over UDP, reached
    the detector on the other side too seldom in CI (docs/architecture.md)."""
    text = os.environ.get(PRIORITY_VARIABLE, '').strip()
    if not text:
        local = os.environ.get(RANGE_VARIABLE, '').strip().upper() == 'LOCALHOST'
        return SUGGESTED_PRIORITY if local else 0
    try:
        priority = int(text)
    except ValueError:
        priority = -1
    if priority != 0 and not MIN_PRIORITY <= priority <= MAX_PRIORITY:
        raise PriorityError(f'{PRIORITY_VARIABLE}={text!r}: use 0 (normal priority) or a SCHED_FIFO priority '
                            f'from {MIN_PRIORITY} to {MAX_PRIORITY}')
    return priority


def threads_of_this_process() -> list[int]:
    return sorted(int(task.name) for task in Path('/proc/self/task').iterdir())


def enter_realtime(priority: int) -> str:
    """Put every thread of this process in SCHED_FIFO at `priority`; one line saying what happened."""
    if priority == 0:
        return f'normal priority ({PRIORITY_VARIABLE}=0, or unset off LOCALHOST discovery)'
    threads = threads_of_this_process()
    try:
        for tid in threads:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
            except ProcessLookupError:
                pass  # a thread that ended meanwhile
    except PermissionError:
        back_to_normal(threads)  # none half set: all or nothing
        return (f'normal priority: real-time priority {priority} not permitted here (needs CAP_SYS_NICE or '
                f'an RLIMIT_RTPRIO of {priority}); other load on this machine can delay commands and joint states')
    return f'real-time priority {priority} (SCHED_FIFO) for its {len(threads)} threads'


def back_to_normal(threads) -> None:
    for tid in threads:
        try:
            os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass  # ended meanwhile, or was never changed

