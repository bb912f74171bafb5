"""Real-time priority for the control path (icub_ros.realtime), without a ROS graph."""
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from rosgraph import ROOT, VENV_BIN, realtime_permitted

from icub_ros.realtime import PRIORITY_VARIABLE, SUGGESTED_PRIORITY, PriorityError, wanted_priority

# A child process with one extra thread before and one after; it prints the message, then the
# policy and priority of every thread it has.
CHILD = """
import os, sys, threading, time
from icub_ros.realtime import enter_realtime
from pathlib import Path
done = threading.Event()
threading.Thread(target=done.wait, daemon=True).start()
message = enter_realtime(int(sys.argv[1]))
threading.Thread(target=done.wait, daemon=True).start()  # made after: inherits the class
time.sleep(0.1)
print(message)
for task in sorted(Path('/proc/self/task').iterdir()):
    tid = int(task.name)
    print(os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
done.set()
"""


# An ordinary user (nobody, no capabilities), as a user who has not been granted real-time
# priority runs the graph; the system's Python in isolated mode, since the venv is root's.
AS_NOBODY = ['setpriv', '--reuid=65534', '--regid=65534', '--clear-groups', '--inh-caps=-all']
SYSTEM_PYTHON = Path('/usr/bin/python3')


def readable_by_others(path: Path) -> bool:
    """Whether a user with none of path's owners' rights can read it (every folder above it
    searchable by others, the file itself readable)."""
    path = path.resolve()
    if not path.stat().st_mode & stat.S_IROTH:
        return False
    return all(parent.stat().st_mode & stat.S_IXOTH for parent in path.parents)


def copy_for_nobody(tmp_dir: Path) -> Path:
    """icub_ros's realtime module (all the child imports) copied where nobody can read it: the
    checkout may lie under a folder that only its owner can enter (a mktemp -d clone, 0700)."""
    package = tmp_dir / 'icub_ros'
    package.mkdir(parents=True)
    for name in ('__init__.py', 'realtime.py'):
        shutil.copy(ROOT / 'ros_ws/src/icub_ros/icub_ros' / name, package / name)
        (package / name).chmod(0o644)
    for folder in (tmp_dir, package):
        folder.chmod(0o755)
    return tmp_dir


def run_child(priority: int, as_nobody: bool = False) -> tuple[str, list[tuple[int, int]]]:
    if as_nobody:
        with tempfile.TemporaryDirectory(prefix='icub-realtime-', dir='/tmp') as tmp:
            where = copy_for_nobody(Path(tmp))
            if not readable_by_others(where / 'icub_ros' / 'realtime.py'):
                pytest.skip(f'user nobody cannot read {where}, where the child\'s code was copied')
            code = f'import sys; sys.path.insert(0, {str(where)!r})\n' + CHILD
            command = [*AS_NOBODY, str(SYSTEM_PYTHON), '-I', '-c', code, str(priority)]
            done = subprocess.run(command, capture_output=True, text=True, timeout=30, cwd='/')
    else:
        done = subprocess.run([sys.executable, '-c', CHILD, str(priority)], capture_output=True, text=True,
                              timeout=30)
    assert done.returncode == 0, done.stderr
    out = done.stdout.splitlines()
    return out[0], [tuple(map(int, line.split())) for line in out[1:]]


def test_priority_40_on_one_machine_unless_the_variable_names_another_or_0(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv(PRIORITY_VARIABLE, raising=False)
    assert wanted_priority() == SUGGESTED_PRIORITY == 40
    monkeypatch.setenv(PRIORITY_VARIABLE, '')
    assert wanted_priority() == 40
    # Across machines none unless asked for (the two-host test failed in CI with it).
    monkeypatch.delenv(PRIORITY_VARIABLE)
    for other in ('SUBNET', 'SYSTEM_DEFAULT'):
        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', other)
        assert wanted_priority() == 0
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE')
    assert wanted_priority() == 0  # rcl's default range is SUBNET
    monkeypatch.setenv(PRIORITY_VARIABLE, '40')
    assert wanted_priority() == 40
    monkeypatch.setenv(PRIORITY_VARIABLE, '0')
    assert wanted_priority() == 0
    monkeypatch.setenv(PRIORITY_VARIABLE, ' 60 ')
    assert wanted_priority() == 60


@pytest.mark.parametrize('text', ['high', '-1', '99', '2.5'])
def test_a_bad_priority_is_one_clear_error(monkeypatch, text):
    monkeypatch.setenv(PRIORITY_VARIABLE, text)
    with pytest.raises(PriorityError, match=rf"ICUB_ROS_REALTIME_PRIORITY='{text}': use 0 .* from 1 to 98"):
        wanted_priority()


def test_every_thread_takes_the_priority_and_a_later_one_inherits_it_or_none_does():
    message, threads = run_child(SUGGESTED_PRIORITY)
    assert len(threads) == 3, threads
    if realtime_permitted():
        assert message == f'real-time priority {SUGGESTED_PRIORITY} (SCHED_FIFO) for its 2 threads'
        assert threads == [(os.SCHED_FIFO, SUGGESTED_PRIORITY)] * 3
    else:  # all or nothing, and said
        assert message.startswith(f'normal priority: real-time priority {SUGGESTED_PRIORITY} not permitted'), message
        assert threads == [(os.SCHED_OTHER, 0)] * 3


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which('setpriv') or not SYSTEM_PYTHON.exists(),
                    reason='needs root (to become nobody), setpriv and /usr/bin/python3')
def test_an_ordinary_user_is_refused_and_no_thread_is_left_half_set():
    message, threads = run_child(SUGGESTED_PRIORITY, as_nobody=True)
    assert message.startswith(f'normal priority: real-time priority {SUGGESTED_PRIORITY} not permitted here'), message
    assert 'CAP_SYS_NICE' in message
    assert threads == [(os.SCHED_OTHER, 0)] * 3


def test_priority_zero_leaves_the_process_as_it_was():
    message, threads = run_child(0)
    assert message == 'normal priority (ICUB_ROS_REALTIME_PRIORITY=0, or unset off LOCALHOST discovery)'
    assert threads == [(os.SCHED_OTHER, 0)] * 3


def test_a_node_on_the_control_path_with_a_bad_priority_stops_with_one_line(ros_env):
    env = {**ros_env, PRIORITY_VARIABLE: 'high'}
    done = subprocess.run([str(VENV_BIN / 'grounding_net')], env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    lines = (done.stdout + done.stderr).strip().splitlines()
    assert len(lines) == 1 and "cannot start: ICUB_ROS_REALTIME_PRIORITY='high'" in lines[0], lines
