"""A clean stop: every node exits 0 with no traceback on SIGINT, on SIGTERM, and on a
second SIGINT during its shutdown, each sent to the node's process group, as a terminal's
Ctrl-C is. (run_graph.sh's own Ctrl-C is tested in test_supervision.py.)"""
from __future__ import annotations

import json
import os
import signal
import time

import pytest
from livegraph import default_checkpoint
from rosgraph import GraphClient, NodeProcess, wait_for
from std_msgs.msg import String

from icub_graph.launch import GraphConfig
from icub_ros.graph import NODES
from icub_ros.qos import STATUS

pytestmark = pytest.mark.graph
ROUNDS = {
    'SIGINT': (signal.SIGINT,),
    'SIGTERM': (signal.SIGTERM,),
    'SIGINT twice': (signal.SIGINT, signal.SIGINT),   # the terminal's, then run_graph.sh's own
}


@pytest.mark.parametrize('signals', ROUNDS.values(), ids=ROUNDS.keys())
def test_every_node_stops_cleanly(ros_env, ros_context, tmp_path, signals):
    config = GraphConfig(checkpoint=str(default_checkpoint()))   # each node as run_graph.sh starts it
    processes = [NodeProcess(name, ros_env, config.arguments(name), tmp_path, new_session=True) for name in NODES]
    client = GraphClient('signal_test')
    ready = client.collect(String, '/grounding/status', STATUS)
    try:
        # Up and working: every node in the graph, and the network has heard the robot.
        up = wait_for(lambda: set(NODES) <= set(client.node.get_node_names()) and any(
            json.loads(m.data)['state'] == 'ready' for _, m in list(ready)), 120)
        assert up, '\n'.join(p.log()[-2000:] for p in processes)
        time.sleep(2.0)   # past start-up: the crashes were seen 3 to 25 s into a running graph
        for k, sig in enumerate(signals):
            for process in processes:
                if process.alive():
                    os.killpg(process.pid, sig)
            if k + 1 < len(signals):
                time.sleep(0.3)   # the second signal arrives while the nodes shut down
        codes = {}
        for process in processes:
            try:
                codes[process.name] = process.process.wait(20)
            except Exception:  # noqa: BLE001 - a hang is a failure, reported below
                codes[process.name] = 'hung'
        logs = {p.name: p.log() for p in processes}
        assert codes == {name: 0 for name in NODES}, (codes, {n: t[-1500:] for n, t in logs.items()})
        for name, text in logs.items():
            assert 'Traceback' not in text and 'RCLError' not in text, f'{name}:\n{text[-3000:]}'
    finally:
        client.close()
        for process in processes:
            if process.alive():
                os.killpg(process.pid, signal.SIGKILL)
            process.stop()
