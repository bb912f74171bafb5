"""The whole graph (bridge, detector, tracker, network) as processes, and a user talking to it,
both the graph harness's (icub_graph): the nodes started as run_graph.sh starts them (without
restarts: a test that kills a node means it), the user its one client."""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from rosgraph import ROOT, wait_for
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from icub_graph.client import GraphClient
from icub_graph.launch import GraphConfig
from icub_graph.supervisor import Supervisor
from icub_ros.qos import COMMAND as RELIABLE
from icub_ros.qos import SENSOR_SUBSCRIBER
from icub_ros.qos import STATUS as STATUS_QOS
from icub_sim.robot import ARM_JOINTS

# The graph's own configuration, as scripts/run_graph.sh uses it.
STEP_PERIOD = GraphConfig().step_period_in_force()


def default_checkpoint() -> Path:
    return Path(os.environ.get('ICUB_TEST_CHECKPOINT', ROOT / 'models' / 'default.pt'))


class LiveGraph:
    """Starts the four nodes (in `namespace`, if given) and a client in the same namespace;
    `say()` sends a command and returns its statuses."""

    def __init__(self, env: dict, checkpoint: Path, log_dir: Path, namespace: str = '', extra_args=None,
                 model_params: str | Path = '', teach: bool = False):
        config = GraphConfig(checkpoint=str(checkpoint), model_params=model_params, namespace=namespace,
                             extra=extra_args or {}, teach=teach)
        self.nodes = config.nodes()
        self.graph = Supervisor(config, env, log_dir, max_restarts=None, say=lambda line: None)
        self.graph.start()
        self.processes = list(self.graph.processes.values())
        self.namespace = namespace.rstrip('/')
        self.client = GraphClient('live_graph_test', namespace=self.namespace)
        self.statuses = self.client.collect(String, self.topic('grounding/status'), STATUS_QOS)
        self.words = self.client.collect(String, self.topic('grounding/words'), RELIABLE)
        self.features = self.client.features
        self.joints = self.client.collect(JointState, self.topic('icub/joint_states'), SENSOR_SUBSCRIBER, keep=200)
        self.setpoints = self.client.collect(JointState, self.topic('icub/right_arm/command'), RELIABLE)
        self.say_pub, self.place_pub = self.client.command_pub, self.client.place_pub

    def topic(self, relative: str) -> str:
        """The absolute name of one of the graph's topics in this graph's namespace."""
        return f'{self.namespace}/{relative}'

    def wait_until_up(self, timeout: float = 90.0) -> None:
        node = self.client.node
        # Node names come before the nodes' own readers are discovered: wait for the readers
        # of the detector's features (network + this test) and of the joint states (detector,
        # tracker, network, this test), or the first command meets a network that saw nothing.
        wired = lambda: (set(self.nodes) <= set(node.get_node_names()) and self.joints  # noqa: E731
                         and node.count_subscribers(self.topic('object_detector/features')) >= 2
                         and node.count_subscribers(self.topic('icub/joint_states')) >= 4)
        if not wait_for(lambda: wired() and self.client.wait_ready(0), timeout):
            raise RuntimeError('graph did not come up:\n' + self.logs())
        for publisher in (self.say_pub, self.place_pub):
            assert self.client.wait_for_subscriber(publisher, 30)
        # And this client's readers of the network's set-points and words are matched with its
        # writers before the first command: a volatile message sent before is heard by nobody.
        for topic in ('icub/right_arm/command', 'grounding/words'):
            assert self.client.wait_for_publisher(self.topic(topic), 30), f'no writer matched on {topic}'

    def logs(self) -> str:
        return self.graph.logs()

    def alive(self) -> bool:
        return self.graph.alive()

    def arm_position(self) -> np.ndarray:
        msg = self.joints[-1][1]
        index = {n: i for i, n in enumerate(msg.name)}
        return np.array([msg.position[index[n]] for n in ARM_JOINTS])

    def place(self, tool: str, features, timeout: float = 20.0) -> None:
        """Place `tool` and wait until the detector has settled on exactly its features (or
        nothing, for NONE): the harness's one rule (icub_graph.settle)."""
        why_not = self.client.place(tool, None if features is None else np.asarray(features, dtype=float), timeout)
        if why_not:
            raise AssertionError(f'{why_not}:\n' + self.logs())

    def send(self, text: str) -> float:
        """Publish a command; returns the time to look for its statuses from."""
        return self.client.send(text)

    def wait_final(self, text: str, since: float, timeout: float = 30.0) -> list[dict]:
        """The statuses of `text` since `since`, up to the final one (done, rejected or aborted)."""
        statuses = self.client.wait_final(text, since, timeout)
        if not statuses or statuses[-1]['state'] not in ('done', 'rejected', 'aborted'):
            raise AssertionError(f'no final status for {text!r}: {statuses}\n' + self.logs())
        return statuses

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
        return self.client.statuses_of(text, since)

    def close(self) -> None:
        self.client.close()
        self.graph.stop()
