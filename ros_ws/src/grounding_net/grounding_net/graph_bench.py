"""Latency of the live graph, printed as one JSON line (scripts/bench_graph.sh).

Against a running graph: places a tool, sends the same command several times and measures
the time from publishing the command to receiving the first arm set-point, plus the
per-step figures the node reports in its status (network step time, and the age of the joint
state a set-point was computed from).
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import rclpy
from sensor_msgs.msg import JointState

from grounding_lab.data import load_dataset
from icub_ros import paths, qos

from .demo import DemoClient


def summary(values) -> dict:
    values = np.asarray(values, dtype=float)
    return {'median': round(float(np.median(values)), 3), 'p95': round(float(np.percentile(values, 95)), 3),
            'max': round(float(values.max()), 3), 'n': int(values.size)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='grounding_bench', description=__doc__.splitlines()[0])
    parser.add_argument('--command', default='USE KNIFE')
    parser.add_argument('--tool', default='KNIFE')
    parser.add_argument('--repeats', type=int, default=5)
    args = parser.parse_args(argv)
    dataset = load_dataset(paths.share_file('grounding_net', paths.DATASET))
    rclpy.init()
    client = DemoClient()
    setpoints: list[float] = []
    client.create_subscription(JointState, 'icub/right_arm/command',
                               lambda _m: setpoints.append(time.monotonic()), qos.COMMAND)
    try:
        if not client.place(args.tool, np.asarray(dataset['features'][args.tool])):
            print(f'grounding_bench: the detector did not report {args.tool}', file=sys.stderr)
            return 2
        first_setpoint_ms, net_ms, loop_ms = [], [], []
        # One unmeasured command first: DDS matching and first-call costs are start-up, not latency.
        client.say(args.command)
        client.spin_until(lambda: False, 1.0)
        for _ in range(args.repeats):
            sent = time.monotonic()
            status = client.say(args.command)
            if status is None or status['state'] != 'done':
                print(f'grounding_bench: {args.command!r} was not done: {status}', file=sys.stderr)
                return 1
            first_setpoint_ms.append((min(t for t in setpoints if t >= sent) - sent) * 1e3)
            steps = [s for s in client.statuses if s['command'] == args.command and s['state'] == 'executing'
                     and s['stamp'] >= time.time() - 60]
            net_ms += [s['net_step_ms'] for s in steps[-12:]]
            loop_ms += [s['joint_state_to_setpoint_ms'] for s in steps[-12:]]
            client.spin_until(lambda: False, 1.0)  # the arm goes home between commands
        print(json.dumps({
            'command': args.command, 'repeats': args.repeats,
            'command_to_first_setpoint_ms': summary(first_setpoint_ms),
            'net_step_ms': summary(net_ms),
            'joint_state_to_setpoint_ms': summary(loop_ms),
        }))
        return 0
    finally:
        client.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
