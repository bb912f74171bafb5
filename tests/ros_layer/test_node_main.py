"""Which executor a node spins in: its own default, unless ICUB_ROS_EXECUTOR names one."""
import pytest

from icub_ros.node_main import EXECUTOR_VARIABLE, StartupError, executor_kind


def test_a_node_spins_in_its_own_default_unless_the_variable_names_one(monkeypatch):
    monkeypatch.delenv(EXECUTOR_VARIABLE, raising=False)
    assert executor_kind() == 'single'  # the graph's nodes
    assert executor_kind('events') == 'events'  # the viewer's
    monkeypatch.setenv(EXECUTOR_VARIABLE, 'single')
    assert executor_kind('events') == 'single'
    monkeypatch.setenv(EXECUTOR_VARIABLE, '')  # set but empty: the default
    assert executor_kind('events') == 'events'


def test_an_unknown_executor_is_one_clear_error(monkeypatch):
    monkeypatch.setenv(EXECUTOR_VARIABLE, 'threads')
    with pytest.raises(StartupError, match=r"ICUB_ROS_EXECUTOR='threads': use one of events, single"):
        executor_kind()


STUCK_NODE = '''
import os, signal, threading, time
from rclpy.node import Node
from icub_ros import node_main
node_main.SHUTDOWN_LIMIT_S = 1.0

class Stuck(Node):
    def __init__(self):
        super().__init__('stuck_teardown')
        threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGTERM)).start()
    def destroy_node(self):
        time.sleep(30)   # a teardown that never ends

raise SystemExit(node_main.run(Stuck, 'stuck_teardown', args=['stuck_teardown']))
'''


def test_a_teardown_that_hangs_says_where_and_exits(tmp_path):
    """A node whose shutdown hangs (once seen in DDS under load) prints every thread's stack and
    exits 1 after SHUTDOWN_LIMIT_S, instead of hanging until a supervisor's SIGKILL."""
    import subprocess
    import sys
    import time
    script = tmp_path / 'stuck.py'
    script.write_text(STUCK_NODE)
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=25)
    assert done.returncode == 1, done.stderr[-2000:]
    assert time.monotonic() - t0 < 20
    assert 'Timeout' in done.stderr and 'destroy_node' in done.stderr, done.stderr[-2000:]
