"""The user's side of the graph (scripts/say.sh, scripts/place.sh): `say` a verbal command and
follow its status; `place` a tool and return once the detector has settled on it.

What `ros2 topic pub --once /grounding/command std_msgs/msg/String "{data: 'USE KNIFE'}"` does,
plus waiting until the network listens (so the command is not published into the void) and
printing /grounding/status until the command is done or rejected. `place` returns only once the
object detector reports the placed tool (icub_graph.settle), so `place.sh KNIFE; say.sh "USE
KNIFE"` typed at once finds the tool in view; or it says why not (exit 1).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from rclpy.utilities import remove_ros_args
from std_msgs.msg import String

from grounding_lab.data import DatasetError, load_dataset

from .cli import Parser, UsageError, guarded
from .client import FINAL_STATES, command_line_client, wait_for
from .model import model_for
from .settle import ANY_TOOL, NO_TOOL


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


def say(argv, ros_args=()) -> int:
    parser = Parser(prog='say', description='Send a verbal command to grounding_net.')
    parser.add_argument('command', help='e.g. "USE KNIFE"')
    parser.add_argument('--timeout', type=float, default=60.0, help='seconds to wait for done')
    parser.add_argument('--no-wait', action='store_true', help='publish and return')
    parser.add_argument('--json', action='store_true', help='print each status as its raw JSON line')
    args = parser.parse_args(argv)
    with command_line_client('say', ros_args) as client:
        try:
            since = client.send(args.command)
        except TimeoutError as err:
            print(f'say: {err}', file=sys.stderr)
            return 2
        if args.no_wait:
            time.sleep(0.2)  # let the reliable writer deliver before the process exits
            return 0
        printed = []

        def follow():
            mine = client.statuses_of(args.command, since)
            for status in mine[len(printed):]:
                print(json.dumps(status) if args.json else status_line(status), flush=True)
                printed.append(status)
            return printed and printed[-1]['state'] in FINAL_STATES
        wait_for(follow, args.timeout)
    if not printed or printed[-1]['state'] not in FINAL_STATES:
        print(f'say: no final status for {args.command!r} within {args.timeout:.0f} s', file=sys.stderr)
        return 2
    return 0 if printed[-1]['state'] == 'done' else 1


def expected_features(tool: str, model_params: str):
    """What the detector reports for `tool` in the model's lexicon: None for NONE, ANY_TOOL for a
    tool the data set does not list."""
    if tool.upper() == NO_TOOL:
        return None
    try:
        features = load_dataset(model_for(model_params).dataset)['features']
    except DatasetError as err:
        raise UsageError(str(err)) from None
    return features.get(tool.upper(), ANY_TOOL)


def place(argv, ros_args=()) -> int:
    parser = Parser(prog='place', description='Place a tool on the simulated table and wait until it is seen.')
    parser.add_argument('tool', help='a tool name (KNIFE ...) or NONE to clear the table')
    parser.add_argument('pose', nargs='*', type=float, help='optional x y [yaw] in metres / radians')
    parser.add_argument('--model', default='', help="the model's params file, for its lexicon's tools")
    parser.add_argument('--timeout', type=float, default=30.0, help='seconds to wait for the detector')
    parser.add_argument('--no-wait', action='store_true', help='publish and return')
    args = parser.parse_args(argv)
    if len(args.pose) not in (0, 2, 3):
        parser.error('give no pose, "x y" or "x y yaw"')
    expected = expected_features(args.tool, args.model)
    text = ' '.join([args.tool] + [repr(v) for v in args.pose])
    with command_line_client('place', ros_args) as client:
        if args.no_wait:
            if not client.wait_for_subscriber(client.place_pub, 15.0, node_name='icub_bridge'):
                print('place: icub_bridge does not subscribe to sim/object: is the graph running?', file=sys.stderr)
                return 2
            client.place_pub.publish(String(data=text))
            time.sleep(0.2)  # let the reliable writer deliver before the process exits
            return 0
        why_not = client.place(text, expected, args.timeout)
    if why_not:
        print(f'place: {why_not}', file=sys.stderr)
        return 1
    print(f'place: the object detector sees {"no tool" if expected is None else args.tool}')
    return 0


def wait_graph(argv, ros_args=()) -> int:
    """Wait until the named nodes are on the graph."""
    parser = Parser(prog='wait-graph', description='Wait until nodes are up.')
    parser.add_argument('nodes', nargs='+')
    parser.add_argument('--timeout', type=float, default=60.0)
    args = parser.parse_args(argv)
    with command_line_client('wait_graph', ros_args) as client:
        missing = client.missing_nodes(args.nodes, args.timeout)
    if missing:
        print(f'wait-graph: not up after {args.timeout:.0f} s: {", ".join(sorted(missing))}', file=sys.stderr)
        return 1
    return 0


def teaching_line(status: dict) -> str:
    """One readable line per word_teacher status."""
    state, command = status.get('state'), status.get('command') or status.get('word') or ''
    if state == 'demonstrating':
        return f'demonstrating {command}: step {status.get("step")} of {status.get("steps")}'
    if state == 'learning':
        return (f'learning      {status.get("epochs")} of at most {status.get("max_epochs")} epochs, error '
                f'{status.get("mse", 0):.2g} (at most {status.get("eta_s")} s more at this rate)')
    if state == 'taught':
        converged = 'converged' if status.get('converged') else 'NOT converged (the epoch cap)'
        abstract = f'{status.get("abstract")} {command.split()[-1]}' if command else ''
        return (f'taught        {command} and {abstract}: {status.get("epochs")} epochs, {converged}, '
                f'mse {status.get("mse", 0):.2g}, model {status.get("model")} running')
    if state == 'undone':
        taught = ', '.join(status.get('taught') or []) or 'none'
        return f'undone        model {status.get("model")} running (taught: {taught})'
    return f'{state:<13} {status.get("reason", "")}'


def hand_target(text: str) -> list[float]:
    try:
        target = [float(v) for v in text.split(',')]
    except ValueError:
        target = []
    if len(target) != 3:
        raise UsageError(f'--target needs three numbers x,y,z (metres), not {text!r}')
    return target


def joint_trajectory(path: str):
    """A JSON file as a trajectory_msgs/JointTrajectory; UsageError (one line) for a bad one."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    try:
        raw = json.loads(Path(path).read_text())
        msg = JointTrajectory(joint_names=[str(n) for n in raw['joint_names']])
        for point in raw['points']:
            sec, nanosec = divmod(round(float(point['time_from_start']) * 1e9), 1_000_000_000)
            msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in point['positions']],
                                                   time_from_start=Duration(sec=sec, nanosec=nanosec)))
    except OSError as err:
        raise UsageError(f'--trajectory {path}: {err.strerror}') from None
    except (ValueError, KeyError, TypeError, AttributeError) as err:
        raise UsageError(f'--trajectory {path} is not a trajectory file ({type(err).__name__}: {err}); '
                         'see --help') from None
    return msg


def teach(argv, ros_args=()) -> int:
    parser = Parser(prog='teach', description='Teach the running robot a new action word (word_teacher).')
    parser.add_argument('word', nargs='?', help='the new action word, e.g. TAP')
    parser.add_argument('tool', nargs='?', help='a tool of the lexicon it is done with, e.g. HAMMER')
    parser.add_argument('--target', default='', help='the hand target x,y,z in metres (the lexicon\'s frame)')
    parser.add_argument('--trajectory', default='', help='a JSON file {"joint_names": [...], "points": '
                        '[{"positions": [...], "time_from_start": S}, ...]}: shown instead of a target')
    parser.add_argument('--iterative', action='store_true', help='three cycles home -> target -> home, not one')
    parser.add_argument('--abstract', default='', help='its abstract word (default: the lexicon\'s for the kind)')
    parser.add_argument('--undo', action='store_true', help='go back to the model before the last lesson')
    parser.add_argument('--timeout', type=float, default=180.0, help='seconds to wait for the lesson')
    parser.add_argument('--json', action='store_true', help='print each status as its raw JSON line')
    args = parser.parse_args(argv)
    trajectory = None
    if args.undo:
        if args.word or args.tool or args.target or args.trajectory or args.abstract or args.iterative:
            parser.error('--undo takes no word, tool or demonstration')
        request = {'undo': True}
    else:
        if not (args.word and args.tool and bool(args.target) != bool(args.trajectory)):
            parser.error('give WORD TOOL and --target X,Y,Z or --trajectory FILE.json (or --undo)')
        request = {'word': args.word, 'tool': args.tool, 'iterative': args.iterative}
        if args.trajectory:
            trajectory = joint_trajectory(args.trajectory)
            request['trajectory'] = True
        else:
            request['target'] = hand_target(args.target)
        if args.abstract:
            request['abstract'] = args.abstract
    started = time.monotonic()
    show = lambda status: print(json.dumps(status) if args.json else teaching_line(status), flush=True)  # noqa: E731
    with command_line_client('teach', ros_args) as client:
        try:
            final = client.teach(request, args.timeout, show, trajectory)
        except TimeoutError as err:
            print(f'teach: {err}', file=sys.stderr)
            return 2
    if final is None:
        print(f'teach: no outcome within {args.timeout:.0f} s', file=sys.stderr)
        return 2
    if final['state'] in ('taught', 'undone'):
        print(f'teach: {final["state"]} in {time.monotonic() - started:.1f} s')
        return 0
    return 1


COMMANDS = {'say': say, 'place': place, 'wait-graph': wait_graph, 'teach': teach}


def _main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # ROS arguments (--ros-args -r __ns:=/robot ...) go to rclpy, the rest to argparse.
    plain = remove_ros_args(['user', *argv])[1:]
    if not plain or plain[0] not in COMMANDS:
        raise UsageError(f'say, place, wait-graph or teach, not {plain[0] if plain else "nothing"!r}')
    return COMMANDS[plain[0]](plain[1:], argv)


main = guarded(_main, 'icub_graph.user')

if __name__ == '__main__':
    sys.exit(main())
