"""Helpers for tests that run real nodes as processes and talk to them over DDS: the graph
harness's own (icub_graph: NodeProcess, GraphClient, wait_for), and what only tests need."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

from icub_graph.client import GraphClient, wait_for  # noqa: F401 (the tests' names for them)
from icub_graph.supervisor import NodeProcess  # noqa: F401

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = ROOT / '.venv' / 'bin'


def realtime_permitted() -> bool:
    """Whether this machine lets this user raise a process to SCHED_FIFO (tried on a sleeper)."""
    sleeper = subprocess.Popen(['sleep', '5'])
    try:
        os.sched_setscheduler(sleeper.pid, os.SCHED_FIFO, os.sched_param(1))
        return True
    except PermissionError:
        return False
    finally:
        sleeper.kill()
        sleeper.wait()


def thread_policies(pid: int) -> dict[int, tuple[int, int]]:
    """{thread id: (scheduling policy, priority)} of every thread of process `pid`."""
    policies = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            policies[int(task.name)] = (os.sched_getscheduler(int(task.name)),
                                        os.sched_getparam(int(task.name)).sched_priority)
        except ProcessLookupError:
            pass  # ended meanwhile
    return policies


def child_pids(pid: int) -> list[int]:
    return [int(c) for task in Path(f'/proc/{pid}/task').iterdir()
            for c in (task / 'children').read_text().split()]
