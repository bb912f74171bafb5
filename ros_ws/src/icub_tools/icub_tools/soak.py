"""A soak of the supervised graph: many random valid and invalid commands, random placements.

`python -m icub_tools.soak --commands 200` (scripts/soak.sh) starts scripts/run_graph.sh,
then for each command: a valid one places its tool at a random spot and says the command at
once (the network must wait for the detector to settle on the new tool, runner.py); an invalid
one says something the parser must refuse. Every command's text is unique (a bracketed tag,
which the parser ignores), so each answer is matched to its command. At the end, one JSON line:
commands, valid, invalid, done, unseen (a valid command refused "no tool in view" / "tool not
yet recognised" while the detector, since the placement, never described one tool unchanged for
the network's settle time: the honest answer when a random spot hides the tool), wrong (a
valid command done as another action, or a valid one rejected otherwise or aborted, or an
invalid one accepted), unanswered (no final status in time), aborted, crashes (a node that
died, from run_graph's log), restarts and the duration. Progress goes to stderr. The graph runs
as a user runs it (icub_graph.process), and the soak talks to it through the harness's client.
"""
from __future__ import annotations

import json
import os
import random
import sys
import tempfile
import time
from pathlib import Path

import rclpy
from std_msgs.msg import String

from grounding_lab.data import load_dataset
from grounding_net.runner import RunnerConfig
from icub_graph.cli import Parser, guarded
from icub_graph.client import FINAL_STATES, GraphClient, wait_for
from icub_graph.model import default_model
from icub_graph.process import GraphProcess
from icub_ros import qos, topics, transport

# Where a tool can lie and the robot still sees it (the spots the system tests use, widened).
PLACE_X, PLACE_Y, PLACE_YAW = (-0.32, -0.26), (0.04, 0.13), (-1.0, 1.2)
INVALID = ('FLY{i} KITE', '', 'USE', 'USE KNIFE HAMMER [{i}]', 'KNIFE USE [{i}]', 'X{i}' * 700,
           '\ufffd\ufffd{i}', 'USE [{i}] KITE', 'SLICE SLICE [{i}]')


class Talker(GraphClient):
    """The soak's client: places tools and says commands at once, keeps the detector's statuses."""

    def __init__(self, name: str = 'soak'):
        super().__init__(name)
        # The detector's statuses, (when heard, status): it says each change of what it sees
        # once, so a status stands until the next one.
        self.detector: list[tuple[float, str]] = []
        self.node.create_subscription(String, topics.DETECTOR_STATUS, self._on_detector, qos.LATEST)

    def wait_wired(self, timeout: float = 60.0) -> bool:
        # The network and the bridge listen, and the detector has seen a first frame.
        return bool(wait_for(lambda: self.command_pub.get_subscription_count() and self.ready_count()
                             and self.place_pub.get_subscription_count() >= 2 and self.features, timeout, 0.1))

    def _on_detector(self, msg: String) -> None:
        try:
            status = json.loads(msg.data).get('status', '?')
        except (json.JSONDecodeError, AttributeError):
            status = '?'
        with self._lock:
            self.detector.append((time.monotonic(), status))

    def detector_since(self, index: int) -> list[tuple[float, str]]:
        """The detector's statuses from `index` on, and the one in force at it."""
        with self._lock:
            return self.detector[max(0, index - 1):]

    def place_now(self, text: str) -> None:
        """Place a tool and return at once: the network must wait for the detector itself."""
        self.place_pub.publish(String(data=text))


def trained_commands(dataset_path: Path) -> list[tuple[str, str, str]]:
    dataset = load_dataset(dataset_path)
    return [(s['action_word'], s['object_word'], s['action']) for s in dataset['sequences'] if s['stage'] in (2, 3)]


def random_placement(rng: random.Random, tool: str) -> str:
    return (f'{tool} {rng.uniform(*PLACE_X):.3f} {rng.uniform(*PLACE_Y):.3f} '
            f'{rng.uniform(*PLACE_YAW):.2f}')


UNSEEN_REASONS = ('no tool in view', 'tool not yet recognised')
# The network takes a tool's features once they have held this long (runner.py); a detector
# that never described one tool unchanged for as long gave it nothing it should have taken.
SETTLE_S = RunnerConfig().settle_time


def steadiest_tool_s(detector: list[tuple[float, str]], placed_at: float, answered_at: float) -> float:
    """The longest the detector described one tool unchanged between the placement and the
    answer (`detector`: (time, status) from the one in force at the placement on; each status
    stands until the next)."""
    ends = [t for t, _ in detector[1:]] + [answered_at]
    return max((min(end, answered_at) - max(t, placed_at)
                for (t, status), end in zip(detector, ends) if status == 'tool'), default=0.0)


def judge(kind: str, expected: str | None, statuses: list[dict], tool_steady_s: float | None = None) -> str:
    """'done', 'rejected' (an invalid command, as it should be), 'unseen', 'wrong', 'aborted'
    or 'unanswered'. 'unseen': a valid command refused because no tool was recognised, while the
    detector itself, after the placement, never described one tool unchanged for SETTLE_S
    (`tool_steady_s`, steadiest_tool_s; None: not known). A random spot can put the tool under
    the hand or out of the camera's view, and then the refusal is the honest answer, not a wrong
    action; a refusal while the detector held a tool steadily is 'wrong'."""
    if not statuses or statuses[-1]['state'] not in FINAL_STATES:
        return 'unanswered'
    final = statuses[-1]
    if final['state'] == 'aborted':
        return 'aborted'
    if kind == 'invalid':
        return 'rejected' if [s['state'] for s in statuses] == ['rejected'] else 'wrong'
    if (final['state'] == 'rejected' and final.get('reason', '').startswith(UNSEEN_REASONS)
            and tool_steady_s is not None and tool_steady_s < SETTLE_S):
        return 'unseen'
    return 'done' if final['state'] == 'done' and final.get('nearest_action') == expected else 'wrong'


def soak(talker: Talker, commands: int, seed: int, invalid_fraction: float, dataset_path: Path,
         progress=None) -> dict:
    """Run the commands against a graph that is up; the counts (no crash or restart figures)."""
    rng = random.Random(seed)
    trained = trained_commands(dataset_path)
    counts = dict(commands=0, valid=0, invalid=0, done=0, rejected=0, unseen=0, wrong=0, unanswered=0,
                  aborted=0)
    wrong_examples, unseen_detector = [], {}
    for i in range(commands):
        if rng.random() < invalid_fraction:
            kind, expected = 'invalid', None
            text = rng.choice(INVALID).format(i=i)
        else:
            kind = 'valid'
            action_word, object_word, expected = rng.choice(trained)
            heard_before, placed_at = len(talker.detector), time.monotonic()
            talker.place_now(random_placement(rng, object_word))
            text = f'{action_word} [soak {i}] {object_word}'
        counts['commands'] += 1
        counts[kind] += 1
        started = time.monotonic()
        statuses = talker.say(text)
        detector = talker.detector_since(heard_before) if kind == 'valid' else []
        steady = steadiest_tool_s(detector, placed_at, time.monotonic()) if detector else None
        verdict = judge(kind, expected, statuses, steady)
        counts[verdict] += 1
        if verdict == 'unseen':  # what the detector said last instead, for the report
            said = detector[-1][1]
            unseen_detector[said] = unseen_detector.get(said, 0) + 1
        if verdict in ('wrong', 'unanswered', 'aborted') and len(wrong_examples) < 10:
            wrong_examples.append({'text': text[:60], 'expected': expected,
                                   'final': statuses[-1] if statuses else None})
        if progress:
            progress(f'soak {i + 1}/{commands}: {kind} {text[:40]!r} -> {verdict} '
                     f'({time.monotonic() - started:.1f} s)')
    counts['examples'] = wrong_examples
    counts['unseen_detector_said'] = unseen_detector
    return counts


def _main(argv=None) -> int:
    parser = Parser(prog='soak', description=__doc__.split('\n\n')[0])
    parser.add_argument('--commands', type=int, default=200, help='how many commands (default 200)')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--invalid-fraction', type=float, default=0.3)
    parser.add_argument('--log-dir', type=Path, default=None, help='graph logs (default: a temporary folder)')
    args = parser.parse_args(argv)
    if args.commands < 1 or not 0.0 <= args.invalid_fraction <= 1.0:
        parser.error('--commands is at least 1 and --invalid-fraction between 0 and 1')
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix='soak-'))
    progress = lambda line: print(line, file=sys.stderr, flush=True)  # noqa: E731
    started = time.monotonic()
    graph = GraphProcess(dict(os.environ), log_dir)
    transport.use_graph_profile()
    rclpy.init()
    talker = None
    try:
        if not graph.wait_ready():
            progress(f'soak: the graph did not come up\n{graph.logs()}')
            return 1
        talker = Talker()
        if not talker.wait_wired():
            progress('soak: nobody listens to grounding/command and sim/object')
            return 1
        counts = soak(talker, args.commands, args.seed, args.invalid_fraction,
                      default_model().dataset, progress)
    finally:
        if talker is not None:
            talker.close()
        rclpy.try_shutdown()
        stop_status = graph.stop()
    counts.update(crashes=graph.crashes(), restarts=graph.restarts(), stop_status=stop_status,
                  duration_s=round(time.monotonic() - started, 1), seed=args.seed, log_dir=str(log_dir))
    print(json.dumps(counts))
    return 0 if counts['wrong'] == counts['unanswered'] == counts['crashes'] == 0 else 1


main = guarded(_main, 'soak')

if __name__ == '__main__':
    sys.exit(main())
