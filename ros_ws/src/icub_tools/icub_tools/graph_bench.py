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

import json
import sys
import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from grounding_lab.data import load_dataset
from icub_graph.cli import Parser, guarded
from icub_graph.client import GraphClient, command_line_client, final_state, wait_for
from icub_graph.model import default_model
from icub_ros import qos, topics
from icub_ros.stamps import stamp_seconds


def summary(values) -> dict:
    """p50/p95/p99/max of `values` (ms) and how many there were."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {'n': 0}
    pct = lambda q: round(float(np.percentile(values, q)), 3)  # noqa: E731
    return {'p50': pct(50), 'p95': pct(95), 'p99': pct(99), 'max': round(float(values.max()), 3),
            'n': int(values.size)}


class LatencyClient(GraphClient):
    def __init__(self):
        super().__init__('grounding_bench')
        self.setpoint_msgs = self.collect(JointState, topics.ARM_COMMAND, qos.COMMAND, keep=100000)

    @property
    def setpoints(self) -> list[tuple[float, float]]:
        """(received, stamped) of every set-point, wall seconds."""
        return [(received, stamp_seconds(m.header.stamp)) for received, m in list(self.setpoint_msgs)]

    def send_timed(self, text: str, timeout: float = 60.0, fresh_publisher: bool = False) -> tuple[float, dict | None]:
        """Publish `text` on the matched publisher (or, fresh_publisher, on a new one, as the
        old benchmark did); (wall time sent, its final status)."""
        publisher = self.command_pub
        if fresh_publisher:
            publisher = self.publisher(String, topics.COMMAND)
            self.wait_for_subscriber(publisher, 15.0)
        sent = time.time()
        publisher.publish(String(data=text))
        return sent, final_state(self.wait_final(text, sent, timeout))


def measure(client: LatencyClient, commands, repeats: int, fresh_publisher: bool = False) -> dict | str:
    """Send each command `repeats` times; the figures, or why a command failed."""
    latency, to_node, in_node, back, net_ms, loop_ms = [], [], [], [], [], []
    for i in range(repeats * len(commands)):
        text = commands[i % len(commands)]
        first_setpoint = len(client.setpoint_msgs)
        sent, status = client.send_timed(text, fresh_publisher=fresh_publisher)
        if status is None or status['state'] != 'done':
            return f'{text!r} was not done: {status}'
        received, stamped = client.setpoints[first_setpoint]
        steps = [s for s in client.statuses_of(text, sent) if s['state'] == 'executing']
        node_ms = steps[0]['command_to_setpoint_ms']
        latency.append((received - sent) * 1e3)
        in_node.append(node_ms)
        back.append((received - stamped) * 1e3)
        to_node.append((stamped - sent) * 1e3 - node_ms)
        net_ms += [s['net_step_ms'] for s in steps]
        loop_ms += [s['joint_state_to_setpoint_ms'] for s in steps]
        print(f'grounding_bench: {i + 1}/{repeats * len(commands)} {text}: first set-point after '
              f'{latency[-1]:.1f} ms', file=sys.stderr, flush=True)
        time.sleep(1.0)  # the arm goes home between commands
    return {'command_to_first_setpoint_ms': summary(latency),
            'command_to_first_setpoint_parts_ms': {'to_node': summary(to_node), 'in_node': summary(in_node),
                                                   'back': summary(back)},
            'net_step_ms': summary(net_ms), 'joint_state_to_setpoint_ms': summary(loop_ms)}


def _main(argv=None) -> int:
    parser = Parser(prog='grounding_bench', description=__doc__.splitlines()[0])
    parser.add_argument('--command', action='append', help='a command to time (repeatable; '
                        'default: USE KNIFE and CHOP KNIFE)')
    parser.add_argument('--tool', default='KNIFE')
    parser.add_argument('--publisher-per-command', action='store_true',
                        help='make a new command publisher for each command and wait for it to match: the '
                        'old benchmark, whose matching wait made the 89 ms outlier')
    parser.add_argument('--repeats', type=int, default=20, help='times each command is sent (default 20)')
    args = parser.parse_args(argv)
    commands = args.command or ['USE KNIFE', 'CHOP KNIFE']
    dataset = load_dataset(default_model().dataset)
    if args.tool not in dataset['features']:
        parser.error(f'unknown tool {args.tool!r}; tools: {", ".join(dataset["features"])}')
    with command_line_client('grounding_bench', factory=LatencyClient) as client:
        why_not = client.place(args.tool, np.asarray(dataset['features'][args.tool]))
        if why_not:
            print(f'grounding_bench: {why_not}', file=sys.stderr)
            return 2
        # One unmeasured command first: first-call costs are start-up, not latency.
        client.send_timed(commands[0])
        wait_for(lambda: False, 1.0)
        figures = measure(client, commands, args.repeats, args.publisher_per_command)
        if isinstance(figures, str):
            print(f'grounding_bench: {figures}', file=sys.stderr)
            return 1
        print(json.dumps({'commands': commands, 'repeats': args.repeats,
                          'publisher': 'per command' if args.publisher_per_command else 'one, matched first',
                          **figures}))
        return 0


main = guarded(_main, 'grounding_bench')

if __name__ == '__main__':
    sys.exit(main())
