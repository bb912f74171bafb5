"""The user's side of the graph: `say` a verbal command and follow its status; `place` a tool.

What `ros2 topic pub --once /grounding/command std_msgs/msg/String "{data: 'USE KNIFE'}"`
does, plus waiting until a subscriber is there (so the command is not published into the
void) and printing /grounding/status until the command is done or rejected.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.utilities import remove_ros_args
from std_msgs.msg import String

from icub_ros import qos
from icub_ros.clients import client_node, publish_string, spin_until

FINAL_STATES = ('done', 'rejected', 'aborted')


def status_line(status: dict) -> str:
    """One readable line per status: accepted / executing k of n / done -> ACTION / rejected: why."""
    state, command = status.get('state'), status.get('command', '')
    if state == 'accepted':
        return (f'accepted   {command!r} as {status.get("words")} '
                f'({status.get("grip")} grip, {status.get("steps")} steps)')
    if state == 'executing':
        return f'executing  {status.get("step")} of {status.get("steps")}'
    if state == 'done':
        return (f'done    -> {status.get("nearest_action")} (DTW {status.get("dtw_to_nearest")}; '
                f'words out: {status.get("words_out")})')
    if state in ('rejected', 'aborted'):
        return f'{state:<10} {command!r}: {status.get("reason")}'
    return f'{state:<10} {command!r}'


def follow_status(node, topic: str, command: str, since: float, timeout: float, as_json: bool) -> dict | None:
    """Print each status of `command` issued after `since`; return the final one."""
    final: list[dict] = []

    def on_status(msg: String, info) -> None:
        try:
            status = json.loads(msg.data)
        except json.JSONDecodeError:
            return
        # When it was sent by the DDS source timestamp (the system clock), not by the status's
        # own stamp: that is sim time when the graph runs on use_sim_time.
        sent = info['source_timestamp'] * 1e-9
        if status.get('command') != command or sent < since or final:
            return
        print(json.dumps(status) if as_json else status_line(status), flush=True)
        if status.get('state') in FINAL_STATES:
            final.append(status)

    node.create_subscription(String, topic, on_status, qos.STATUS)
    spin_until(node, lambda: final, timeout)
    return final[0] if final else None


def say(argv, ros_args=()) -> int:
    parser = argparse.ArgumentParser(prog='say', description='Send a verbal command to grounding_net.')
    parser.add_argument('command', help='e.g. "USE KNIFE"')
    parser.add_argument('--topic', default='grounding/command', help='relative names follow __ns')
    parser.add_argument('--status-topic', default='grounding/status')
    parser.add_argument('--timeout', type=float, default=60.0, help='seconds to wait for done')
    parser.add_argument('--no-wait', action='store_true', help='publish and return')
    parser.add_argument('--json', action='store_true', help='print each status as its raw JSON line')
    args = parser.parse_args(argv)
    with client_node('say', ros_args) as node:
        try:
            since = time.time()
            if not args.no_wait:
                # Subscribe before publishing so the "accepted" status cannot be missed.
                node.create_subscription(String, args.status_topic, lambda _: None, qos.STATUS)
            publish_string(node, args.topic, args.command, timeout=15.0)
        except TimeoutError as err:
            print(err, file=sys.stderr)
            return 2
        if args.no_wait:
            time.sleep(0.2)  # let the reliable writer deliver before the process exits
            return 0
        final = follow_status(node, args.status_topic, args.command, since, args.timeout, args.json)
    if final is None:
        print(f'no final status for {args.command!r} within {args.timeout:.0f} s', file=sys.stderr)
        return 2
    return 0 if final['state'] == 'done' else 1


def place(argv, ros_args=()) -> int:
    parser = argparse.ArgumentParser(prog='place', description='Place a tool on the simulated table.')
    parser.add_argument('tool', help='a tool name (KNIFE ...) or NONE to clear the table')
    parser.add_argument('pose', nargs='*', type=float, help='optional x y [yaw] in metres / radians')
    parser.add_argument('--topic', default='sim/object')
    parser.add_argument('--wait-for-node', default='icub_bridge', metavar='NAME',
                        help="publish once this node's reader is matched (default icub_bridge; '' for any)")
    args = parser.parse_args(argv)
    if len(args.pose) not in (0, 2, 3):
        parser.error('give no pose, "x y" or "x y yaw"')
    with client_node('place', ros_args) as node:
        try:
            publish_string(node, args.topic, ' '.join([args.tool] + [repr(v) for v in args.pose]), 15.0,
                           node_name=args.wait_for_node or None)
        except TimeoutError as err:
            print(err, file=sys.stderr)
            return 2
        time.sleep(0.2)  # let the reliable writer deliver before the process exits
    return 0


def wait_graph(argv, ros_args=()) -> int:
    """Wait until the named nodes are on the graph (what run_graph.sh waits for)."""
    parser = argparse.ArgumentParser(prog='wait-graph', description='Wait until nodes are up.')
    parser.add_argument('nodes', nargs='+')
    parser.add_argument('--timeout', type=float, default=60.0)
    args = parser.parse_args(argv)
    with client_node('wait_graph', ros_args) as node:
        deadline = time.monotonic() + args.timeout
        missing = set(args.nodes)
        while missing and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.2)
            missing = set(args.nodes) - set(node.get_node_names())
        # Names come before the nodes' readers are discovered; the network must hear the
        # detector before a first command can find a tool in view.
        while time.monotonic() < deadline and not missing and 'grounding_net' in args.nodes \
                and node.count_subscribers('object_detector/features') == 0:
            rclpy.spin_once(node, timeout_sec=0.2)
    if missing:
        print(f'not up after {args.timeout:.0f} s: {", ".join(sorted(missing))}', file=sys.stderr)
        return 1
    return 0


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # ROS arguments (--ros-args -r __ns:=/robot ...) go to rclpy, the rest to argparse.
    plain = remove_ros_args(['user_commands', *argv])[1:]
    commands = {'say': say, 'place': place, 'wait-graph': wait_graph}
    if not plain or plain[0] not in commands:
        print('usage: python -m grounding_net.user_commands {say,place,wait-graph} ... [--ros-args ...]',
              file=sys.stderr)
        return 2
    return commands[plain[0]](plain[1:], argv)


if __name__ == '__main__':
    sys.exit(main())
