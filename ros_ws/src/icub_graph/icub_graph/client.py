"""The one client of the graph: place a tool and wait until the detector has settled on it, say
a command and follow its statuses, wait for the graph to be up.

A node of its own, spun in a background thread, so its callers (a script, the demo, the soak,
a benchmark, a test) wait on plain lists. Every status is kept with the time its writer sent
it (the DDS source timestamp: the system clock, also when the graph runs on sim time), so a
command's statuses are told from older ones by when they were sent. Relative topic names
follow the client's namespace (`__ns:=/robot1` on the command line, or `namespace`).
"""
from __future__ import annotations

import contextlib
import json
import os
import threading
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray, String

from grounding_net.runner import echo
from icub_ros import qos, topics, transport
from icub_ros.clients import subscribers_matched

from .settle import ANY_TOOL, NO_TOOL, PlacementWatch

FINAL_STATES = ('done', 'rejected', 'aborted')
TEACH_FINAL_STATES = ('taught', 'undone', 'refused', 'failed')   # word_teacher's, on grounding/teaching
TEACHER = 'word_teacher'
PLACE_RESEND_S = 5.0   # a placement the bridge's reader missed (sent as it was matched) is sent again


def wait_for(predicate, timeout: float, interval: float = 0.05):
    """Poll `predicate` until it returns a truthy value or `timeout` s pass; return its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(interval)


class GraphClient:
    def __init__(self, name: str = 'graph_client', namespace: str = ''):
        self.node = Node(f'{name}_{os.getpid()}_{time.monotonic_ns() % 100000}', namespace=namespace)
        self._lock = threading.Lock()
        self.subscriptions = {}   # topic -> the subscription collect() made
        self.statuses: list[tuple[float, float, dict]] = []   # (heard, sent: wall s, status)
        self.features: list[tuple[float, np.ndarray]] = []    # (heard, values), the last 10000
        self._watches: list[PlacementWatch] = []
        self.node.create_subscription(String, topics.STATUS, self._on_status, qos.STATUS_READER)
        self.subscriptions[topics.FEATURES] = self.node.create_subscription(
            Float32MultiArray, topics.FEATURES, self._on_features, qos.LATEST)
        self.command_pub = self.node.create_publisher(String, topics.COMMAND, qos.COMMAND)
        self.place_pub = self.node.create_publisher(String, topics.PLACE, qos.COMMAND)
        self._teach_pub = self._teaching = None   # made by the first teach()
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    # --- what it hears ---------------------------------------------------------------------
    def collect(self, msg_type, topic: str, qos_profile=None, keep: int = 10000):
        """Subscribe; returns a list that fills with (monotonic time heard, msg), the last `keep`."""
        received: list = []

        def on_message(msg):
            with self._lock:
                received.append((time.monotonic(), msg))
                del received[:-keep]
        self.subscriptions[topic] = self.node.create_subscription(
            msg_type, topic, on_message, qos_profile if qos_profile is not None else qos.SENSOR_SUBSCRIBER)
        return received

    def publisher(self, msg_type, topic: str, qos_profile=None):
        return self.node.create_publisher(msg_type, topic, qos_profile if qos_profile is not None else qos.COMMAND)

    def _on_status(self, msg: String, info) -> None:
        try:
            status = json.loads(msg.data)
        except json.JSONDecodeError:
            return
        if isinstance(status, dict):
            with self._lock:
                self.statuses.append((time.monotonic(), info['source_timestamp'] * 1e-9, status))

    def _on_features(self, msg: Float32MultiArray) -> None:
        now, values = time.monotonic(), np.asarray(msg.data, dtype=float)
        with self._lock:
            self.features.append((now, values))
            del self.features[:-10000]
            for watch in self._watches:
                watch.on_features(now, values)

    def statuses_of(self, text: str, since: float = 0.0) -> list[dict]:
        """The statuses of command `text` (as the network echoes it) sent at or after `since` (wall s)."""
        echoed = echo(text)
        with self._lock:
            return [s for _, sent, s in self.statuses if sent >= since and s.get('command') == echoed
                    and s.get('state') != 'ready']

    def ready_count(self) -> int:
        """How often the network said 'ready' (it hears the robot, again after a loss)."""
        with self._lock:
            return sum(s.get('state') == 'ready' for _, _, s in self.statuses)

    # --- the graph ---------------------------------------------------------------------------
    def wait_for_subscriber(self, publisher, timeout: float = 15.0, node_name: str | None = None) -> bool:
        return bool(wait_for(lambda: subscribers_matched(self.node, publisher, node_name), timeout))

    def wait_for_publisher(self, topic: str, timeout: float = 10.0) -> bool:
        """True once collect()'s reader on `topic` is matched with a writer: a volatile message
        sent before that (a node's first one, on a graph that came up fast) is not heard."""
        subscription = self.subscriptions[topic]
        return bool(wait_for(lambda: subscription.get_publisher_count() > 0, timeout))

    def missing_nodes(self, names, timeout: float) -> set[str]:
        """The nodes of `names` not on the graph within `timeout` s (none: the graph is up). The
        network must also hear the detector, or a first command finds no tool in view: node
        names come before their readers are discovered."""
        missing = lambda: set(names) - set(self.node.get_node_names())  # noqa: E731
        wired = lambda: 'grounding_net' not in names or self.node.count_subscribers(topics.FEATURES) > 1  # noqa: E731
        wait_for(lambda: not missing() and wired(), timeout, interval=0.2)
        return missing()

    def wait_ready(self, timeout: float) -> bool:
        """True once the network has said 'ready' and hears commands."""
        return bool(wait_for(lambda: self.ready_count() and self.command_pub.get_subscription_count(), timeout))

    # --- place -------------------------------------------------------------------------------
    def place(self, text: str, expected=ANY_TOOL, timeout: float = 20.0) -> str:
        """Place a tool ('KNIFE', 'HAMMER -0.30 0.05 0.4', 'NONE') and wait until the detector has
        settled on it (icub_graph.settle); '' then, else why not. `expected`: the tool's features
        (None for NONE; ANY_TOOL: whichever tool it is)."""
        if text.split()[0].upper() == NO_TOOL:
            expected = None
        if not self.wait_for_subscriber(self.place_pub, 15.0, node_name='icub_bridge'):
            return f'icub_bridge does not subscribe to {self.place_pub.topic_name}: is the graph running?'
        if not self.wait_for_publisher(topics.FEATURES, 15.0):
            return f'nobody publishes {self.subscriptions[topics.FEATURES].topic_name}: is object_detector running?'
        wait_for(lambda: self.features, 2.0)   # the detector's last word (latched) before the placement
        deadline = time.monotonic() + timeout
        watch, sent_at = self._placed(text, expected), time.monotonic()
        while not watch.done and time.monotonic() < deadline:
            time.sleep(0.05)
            if not (watch.seen_tool or watch.elsewhere) and time.monotonic() - sent_at > PLACE_RESEND_S:
                self._forget(watch)   # nothing of it seen: the bridge may have missed it
                watch, sent_at = self._placed(text, expected), time.monotonic()
        self._forget(watch)
        return '' if watch.done else f'{text} placed, but after {timeout:.0f} s {watch.why_not()}'

    def _placed(self, text: str, expected) -> PlacementWatch:
        with self._lock:
            before = self.features[-1][1] if self.features else None
            watch = PlacementWatch(time.monotonic(), before, expected)
            self._watches.append(watch)
        self.place_pub.publish(String(data=text))
        return watch

    def _forget(self, watch: PlacementWatch) -> None:
        with self._lock:
            self._watches.remove(watch)

    # --- say ---------------------------------------------------------------------------------
    def send(self, text: str) -> float:
        """Publish a command (once the network's reader is matched); the wall time to look for
        its statuses from."""
        if not self.wait_for_subscriber(self.command_pub, 15.0):
            raise TimeoutError(f'nobody subscribes to {self.command_pub.topic_name} after 15 s: is the graph '
                               'running (scripts/run_graph.sh) on this ROS_DOMAIN_ID?')
        since = time.time()
        self.command_pub.publish(String(data=text))
        return since

    def wait_final(self, text: str, since: float, timeout: float = 30.0) -> list[dict]:
        """The statuses of `text` since `since` up to its final one (done, rejected, aborted);
        those heard so far if none is final within `timeout` s."""
        def final():
            mine = self.statuses_of(text, since)
            return mine if mine and mine[-1]['state'] in FINAL_STATES else None
        return wait_for(final, timeout) or self.statuses_of(text, since)

    def say(self, text: str, timeout: float = 30.0) -> list[dict]:
        """Say `text`; its statuses up to the final one (the last is not final: unanswered)."""
        return self.wait_final(text, self.send(text), timeout)

    # --- teach ------------------------------------------------------------------------------
    def teach(self, request: dict, timeout: float = 120.0, on_status=None, trajectory=None) -> dict | None:
        """Send a teach request to word_teacher and follow grounding/teaching; its final status
        (taught, undone, refused, failed), or None if none came within `timeout` s.
        `trajectory` (a JointTrajectory) is published first, for a request with "trajectory".
        TimeoutError where no word_teacher listens."""
        if self._teach_pub is None:
            self._teach_pub = self.publisher(String, topics.TEACH, qos.COMMAND_QUEUE)
            self._teaching = self.collect(String, topics.TEACHING, qos.STATUS_READER)
        if not self.wait_for_subscriber(self._teach_pub, 15.0, node_name=TEACHER):
            raise TimeoutError('no word_teacher on the graph after 15 s: start the graph with '
                               'scripts/run_graph.sh --teach')
        if trajectory is not None:
            from trajectory_msgs.msg import JointTrajectory
            publisher = self.publisher(JointTrajectory, topics.TEACH_TRAJECTORY, qos.LATEST)
            if not self.wait_for_subscriber(publisher, 15.0, node_name=TEACHER):
                raise TimeoutError(f'word_teacher does not hear {topics.TEACH_TRAJECTORY} after 15 s')
            publisher.publish(trajectory)
            time.sleep(0.2)   # delivered before the request that refers to it
        word = 'undo' if request.get('undo') else str(request.get('word', '')).strip().upper()
        sent, seen = time.monotonic(), [0]
        self._teach_pub.publish(String(data=json.dumps(request)))

        def final():
            with self._lock:
                mine = [json.loads(m.data) for heard, m in self._teaching if heard >= sent]
            mine = [s for s in mine if s.get('word') in (word, None)]
            for status in mine[seen[0]:]:
                if on_status is not None:
                    on_status(status)
            seen[0] = len(mine)
            return next((s for s in mine if s.get('state') in TEACH_FINAL_STATES), None)
        return wait_for(final, timeout)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._thread.join(timeout=2)


def final_state(statuses: list[dict]) -> dict | None:
    return statuses[-1] if statuses and statuses[-1]['state'] in FINAL_STATES else None


@contextlib.contextmanager
def command_line_client(name: str, ros_args=(), factory=GraphClient):
    """A client (GraphClient, or `factory()`: a tool's own kind of it) for a command-line tool, in
    a ROS context of its own (its --ros-args apply: remapping, __ns), shut down however it ends."""
    transport.use_graph_profile()
    rclpy.init(args=[name, *ros_args])
    client = factory(name) if factory is GraphClient else factory()
    try:
        yield client
    finally:
        client.close()
        rclpy.try_shutdown()
