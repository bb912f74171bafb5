"""Helpers for tests that run real nodes as processes and talk to them over DDS."""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = ROOT / '.venv' / 'bin'


def wait_for(predicate, timeout: float, interval: float = 0.05):
    """Poll `predicate` until it returns a truthy value or `timeout` s pass; return it."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval)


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


class NodeProcess:
    """A node started as a subprocess; stopped by its own PID only."""

    def __init__(self, executable: str, env: dict, args=(), log_dir: Path | None = None,
                 name: str | None = None, new_session: bool = False):
        self.name = name or executable
        command = [str(VENV_BIN / executable) if (VENV_BIN / executable).exists() else executable,
                   *args]
        log_dir = Path(log_dir or '/tmp')
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / f'{self.name}-{os.getpid()}-{time.monotonic_ns()}.log'
        self._log = open(self.log_path, 'w')
        # new_session: a process group of its own, to be signalled as a terminal does (killpg)
        self.process = subprocess.Popen(command, env=env, stdout=self._log,
                                        stderr=subprocess.STDOUT, cwd=ROOT, start_new_session=new_session)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT (the node's clean shutdown path), then SIGKILL if it hangs."""
        if self.alive():
            os.kill(self.pid, signal.SIGINT)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.pid, signal.SIGKILL)
                self.process.wait(5)
        self._log.close()
        return self.process.returncode


class GraphClient:
    """A node of the test's own, spun in a background thread."""

    def __init__(self, name: str = 'test_client'):
        self.node = Node(f'{name}_{os.getpid()}_{time.monotonic_ns() % 100000}')
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()
        self._lock = threading.Lock()
        self.subscriptions = {}  # topic -> the subscription collect() made

    def collect(self, msg_type, topic: str, qos=None, keep: int = 10000):
        """Subscribe; returns a list that fills with (receive_time, msg)."""
        received: list = []

        def on_message(msg):
            with self._lock:
                received.append((time.monotonic(), msg))
                del received[:-keep]
        self.subscriptions[topic] = self.node.create_subscription(
            msg_type, topic, on_message, qos if qos is not None else qos_profile_sensor_data)
        return received

    def publisher(self, msg_type, topic: str, qos=None):
        return self.node.create_publisher(msg_type, topic, qos if qos is not None else QoSProfile(depth=10))

    def wait_for_subscriber(self, publisher, timeout: float = 10.0) -> bool:
        return bool(wait_for(lambda: publisher.get_subscription_count() > 0, timeout))

    def wait_for_publisher(self, topic: str, timeout: float = 10.0) -> bool:
        """True once collect()'s reader on `topic` is matched with a writer: a volatile message
        sent before that (a node's first one, on a graph that came up fast) is not heard."""
        subscription = self.subscriptions[topic]
        return bool(wait_for(lambda: subscription.get_publisher_count() > 0, timeout))

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._thread.join(timeout=2)
