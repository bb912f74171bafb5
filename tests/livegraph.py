"""The whole graph (bridge, detector, tracker, network) as processes, and a user talking to it."""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
from rosgraph import ROOT, GraphClient, NodeProcess, wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String

from icub_ros.graph import NODES, node_params, params_file
from icub_ros.qos import COMMAND as RELIABLE
from icub_ros.qos import SENSOR_SUBSCRIBER
from icub_ros.qos import STATUS as STATUS_QOS
from icub_sim.robot import ARM_JOINTS

# The graph's own configuration, as scripts/run_graph.sh uses it.
STEP_PERIOD = node_params('grounding_net')['step_period']


def default_checkpoint() -> Path:
    return Path(os.environ.get('ICUB_TEST_CHECKPOINT', ROOT / 'models' / 'default.pt'))


class LiveGraph:
    """Starts the four nodes with config/graph.yaml (in `namespace`, if given) and a client
    in the same namespace; `say()` sends a command and returns its statuses."""

    def __init__(self, env: dict, checkpoint: Path, log_dir: Path, namespace: str = '', extra_args=None):
        common = ['--ros-args', '--params-file', str(params_file())]
        if namespace:
            common += ['-r', f'__ns:={namespace}']
        extra = {'grounding_net': ['-p', f'checkpoint:={checkpoint}'], **(extra_args or {})}
        self.processes = [NodeProcess(name, env, common + extra.get(name, []), log_dir) for name in NODES]
        self.namespace = namespace.rstrip('/')
        self.client = GraphClient('live_graph_test')
        self.statuses = self.client.collect(String, self.topic('grounding/status'), STATUS_QOS)
        self.words = self.client.collect(String, self.topic('grounding/words'), RELIABLE)
        self.features = self.client.collect(Float32MultiArray, self.topic('object_detector/features'), RELIABLE)
        self.joints = self.client.collect(JointState, self.topic('icub/joint_states'), SENSOR_SUBSCRIBER, keep=200)
        self.setpoints = self.client.collect(JointState, self.topic('icub/right_arm/command'), RELIABLE)
        self.say_pub = self.client.publisher(String, self.topic('grounding/command'), RELIABLE)
        self.place_pub = self.client.publisher(String, self.topic('sim/object'), RELIABLE)

    def topic(self, relative: str) -> str:
        """The absolute name of one of the graph's topics in this graph's namespace."""
        return f'{self.namespace}/{relative}'

    def wait_until_up(self, timeout: float = 90.0) -> None:
        node = self.client.node
        # Node names come before the nodes' own readers are discovered: wait for the readers
        # of the detector's features (network + this test) and of the joint states (detector,
        # tracker, network, this test), or the first command meets a network that saw nothing.
        wired = lambda: (set(NODES) <= set(node.get_node_names()) and self.joints
                         and node.count_subscribers(self.topic('object_detector/features')) >= 2
                         and node.count_subscribers(self.topic('icub/joint_states')) >= 4)
        ready = lambda: any(json.loads(m.data)['state'] == 'ready' for _, m in list(self.statuses))
        if not wait_for(lambda: wired() and ready(), timeout):
            raise RuntimeError('graph did not come up:\n' + self.logs())
        for publisher in (self.say_pub, self.place_pub):
            assert self.client.wait_for_subscriber(publisher, 30)
        # And this client's readers of the network's set-points and words are matched with its
        # writers before the first command: a volatile message sent before is heard by nobody.
        for topic in ('icub/right_arm/command', 'grounding/words'):
            assert self.client.wait_for_publisher(self.topic(topic), 30), f'no writer matched on {topic}'

    def logs(self) -> str:
        return '\n'.join(f'--- {p.name} (alive={p.alive()}) ---\n{p.log()[-3000:]}' for p in self.processes)

    def alive(self) -> bool:
        return all(p.alive() for p in self.processes)

    def arm_position(self) -> np.ndarray:
        msg = self.joints[-1][1]
        index = {n: i for i, n in enumerate(msg.name)}
        return np.array([msg.position[index[n]] for n in ARM_JOINTS])

    def place(self, tool: str, features, timeout: float = 20.0, stable_for: float = 1.0) -> None:
        """Place `tool` and wait until the detector has reported exactly its features (or
        nothing, for NONE) for `stable_for` seconds: the head settles on it first."""
        self.place_pub.publish(String(data=tool))
        since = time.monotonic()
        expected = None if features is None else np.asarray(features, dtype=float)

        def matches(msg):
            values = np.asarray(msg.data, dtype=float)
            if expected is None:
                return values.size == 0
            return values.size == 16 and np.array_equal(values, expected)

        def stable():
            now = time.monotonic()
            recent = [(t, m) for t, m in list(self.features) if t > max(since + 0.3, now - stable_for)]
            return now - since > stable_for + 0.3 and len(recent) >= 3 and all(matches(m) for _, m in recent)
        if not wait_for(stable, timeout):
            raise AssertionError(f'detector did not settle on {tool} within {timeout} s:\n' + self.logs())

    def send(self, text: str) -> float:
        """Publish a command; returns the time to look for its statuses from."""
        since = time.time()
        self.say_pub.publish(String(data=text))
        return since

    def wait_final(self, text: str, since: float, timeout: float = 30.0) -> list[dict]:
        """The statuses of `text` since `since`, up to the final one (done, rejected or aborted)."""
        def final():
            mine = self.statuses_of(text, since)
            return mine if mine and mine[-1]['state'] in ('done', 'rejected', 'aborted') else None
        result = wait_for(final, timeout)
        if not result:
            raise AssertionError(f'no final status for {text!r}: {self.statuses_of(text, since)}\n' + self.logs())
        return result

    def wait_for_state(self, text: str, since: float, state: str, timeout: float = 10.0) -> None:
        if not wait_for(lambda: any(s['state'] == state for s in self.statuses_of(text, since)), timeout):
            raise AssertionError(f'{text!r} never reached {state!r}: {self.statuses_of(text, since)}')

    def say(self, text: str, timeout: float = 30.0) -> list[dict]:
        return self.wait_final(text, self.send(text), timeout)

    def still_for(self, seconds: float) -> float:
        """How far (rad, max over arm joints) the arm moves during the next `seconds`."""
        before = self.arm_position()
        time.sleep(seconds)
        return float(np.abs(self.arm_position() - before).max())

    def statuses_of(self, text: str, since: float) -> list[dict]:
        out = []
        for _stamp, msg in list(self.statuses):
            status = json.loads(msg.data)
            if status['command'] == text and status['stamp'] >= since:
                out.append(status)
        return out

    def close(self) -> None:
        self.client.close()
        for process in self.processes:
            process.stop()
