"""Latency of the live graph, printed as one JSON line (scripts/bench_graph.sh).

Against a running graph: places a tool, sends commands one after another and measures the
time from publishing a command to receiving its first arm set-point (p50/p95/p99/max), split
into its parts, plus the per-step figures the node reports in its status (network step time,
and the age of the joint state a set-point was computed from).

The parts of command -> first set-point, all on this machine's wall clock:
  to_node      publishing the command -> the node's command callback (transport, the node's
               executor queue)
  in_node      the callback -> the set-point published (parsing, latching, the first network
               step; the node reports it as command_to_setpoint_ms)
  back         the set-point's stamp -> this client's callback (transport, this client's queue)
The client is lean on purpose: it holds one command publisher, matched before the first
timed command (a publisher made per command waits for DDS matching, which was the 89 ms
outlier), and subscribes only to what it measures.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String

from grounding_lab.data import load_dataset
from icub_ros import paths, qos
from icub_ros.clients import publish_string, spin_until, wait_for_subscriber
from icub_ros.stamps import stamp_seconds

from .demo import place_and_settle

FINAL_STATES = ('done', 'rejected', 'aborted')


def summary(values) -> dict:
    """p50/p95/p99/max of `values` (ms) and how many there were."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {'n': 0}
    pct = lambda q: round(float(np.percentile(values, q)), 3)  # noqa: E731
    return {'p50': pct(50), 'p95': pct(95), 'p99': pct(99), 'max': round(float(values.max()), 3),
            'n': int(values.size)}


class LatencyClient(Node):
    def __init__(self):
        super().__init__('grounding_bench')
        self.statuses: list[dict] = []
        self.features: list[tuple[float, np.ndarray]] = []
        self.setpoints: list[tuple[float, float]] = []   # (received, stamped), wall seconds
        self.command_publisher = self.create_publisher(String, 'grounding/command', qos.COMMAND)
        self.create_subscription(String, 'grounding/status', lambda m: self.statuses.append(json.loads(m.data)),
                                 qos.STATUS)
        self.create_subscription(Float32MultiArray, 'object_detector/features',
                                 lambda m: self.features.append((time.monotonic(), np.array(m.data))), qos.LATEST)
        self.create_subscription(JointState, 'icub/right_arm/command', self._on_setpoint, qos.COMMAND)

    def _on_setpoint(self, msg: JointState) -> None:
        self.setpoints.append((time.time(), stamp_seconds(msg.header.stamp)))

    def place(self, tool: str, expected) -> bool:
        return place_and_settle(self, self.features, tool, expected)

    def send(self, text: str, timeout: float = 60.0, fresh_publisher: bool = False) -> tuple[float, dict | None]:
        """Publish `text` on the matched publisher (or, fresh_publisher, on a new one, as the
        old benchmark and say.sh do); (wall time sent, its final status)."""
        first = len(self.statuses)
        sent = time.time()
        if fresh_publisher:
            publish_string(self, 'grounding/command', text, 15.0)
        else:
            self.command_publisher.publish(String(data=text))
        final = lambda: next((s for s in self.statuses[first:] if s['command'] == text  # noqa: E731
                              and s['state'] in FINAL_STATES), None)
        return sent, spin_until(self, final, timeout)


def measure(client: LatencyClient, commands, repeats: int, fresh_publisher: bool = False) -> dict | str:
    """Send each command `repeats` times; the figures, or why a command failed."""
    latency, to_node, in_node, back, net_ms, loop_ms = [], [], [], [], [], []
    for i in range(repeats * len(commands)):
        text = commands[i % len(commands)]
        first_status, first_setpoint = len(client.statuses), len(client.setpoints)
        sent, status = client.send(text, fresh_publisher=fresh_publisher)
        if status is None or status['state'] != 'done':
            return f'{text!r} was not done: {status}'
        received, stamped = client.setpoints[first_setpoint]
        steps = [s for s in client.statuses[first_status:] if s['state'] == 'executing']
        node_ms = steps[0]['command_to_setpoint_ms']
        latency.append((received - sent) * 1e3)
        in_node.append(node_ms)
        back.append((received - stamped) * 1e3)
        to_node.append((stamped - sent) * 1e3 - node_ms)
        net_ms += [s['net_step_ms'] for s in steps]
        loop_ms += [s['joint_state_to_setpoint_ms'] for s in steps]
        print(f'grounding_bench: {i + 1}/{repeats * len(commands)} {text}: first set-point after '
              f'{latency[-1]:.1f} ms', file=sys.stderr, flush=True)
        spin_until(client, lambda: False, 1.0)  # the arm goes home between commands
    return {'command_to_first_setpoint_ms': summary(latency),
            'command_to_first_setpoint_parts_ms': {'to_node': summary(to_node), 'in_node': summary(in_node),
                                                   'back': summary(back)},
            'net_step_ms': summary(net_ms), 'joint_state_to_setpoint_ms': summary(loop_ms)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='grounding_bench', description=__doc__.splitlines()[0])
    parser.add_argument('--command', action='append', help='a command to time (repeatable; '
                        'default: USE KNIFE and CHOP KNIFE)')
    parser.add_argument('--tool', default='KNIFE')
    parser.add_argument('--publisher-per-command', action='store_true',
                        help='make a new command publisher for each command and wait for it to match (as '
                        'say.sh does): the old benchmark, whose matching wait made the 89 ms outlier')
    parser.add_argument('--repeats', type=int, default=20, help='times each command is sent (default 20)')
    args = parser.parse_args(argv)
    commands = args.command or ['USE KNIFE', 'CHOP KNIFE']
    dataset = load_dataset(paths.share_file('grounding_net', paths.DATASET))
    rclpy.init()
    client = LatencyClient()
    try:
        if not wait_for_subscriber(client, client.command_publisher, 15.0):
            print('grounding_bench: nobody subscribes to grounding/command: is the graph running?', file=sys.stderr)
            return 2
        if not client.place(args.tool, np.asarray(dataset['features'][args.tool])):
            print(f'grounding_bench: the detector did not report {args.tool}', file=sys.stderr)
            return 2
        # One unmeasured command first: first-call costs are start-up, not latency.
        client.send(commands[0])
        spin_until(client, lambda: False, 1.0)
        figures = measure(client, commands, args.repeats, args.publisher_per_command)
        if isinstance(figures, str):
            print(f'grounding_bench: {figures}', file=sys.stderr)
            return 1
        print(json.dumps({'commands': commands, 'repeats': args.repeats,
                          'publisher': 'per command' if args.publisher_per_command else 'one, matched first',
                          **figures}))
        return 0
    finally:
        client.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
