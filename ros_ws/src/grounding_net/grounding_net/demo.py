"""Drive a running graph through commands and show what the robot did (scripts/demo.sh).

For each (command, tool): place the tool, wait until the detector sees it, save what the
iCub sees, say the command, wait until it is done, then print the nearest trained action
and save a picture of the executed joint trajectory against the trained one.
    python -m grounding_net.demo --out out/demo "USE KNIFE=KNIFE" "CHOP HAMMER=KNIFE"
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import Float32MultiArray, String

from grounding_lab.data import load_dataset
from icub_ros import paths, qos
from icub_ros.clients import publish_string, spin_until
from icub_ros.images import ImageConversionError, image_to_rgb

from .verbal_command import VerbalCommandError, parse_command

TOUR_COMMANDS = 8


class DemoClient(Node):
    def __init__(self):
        super().__init__('grounding_demo')
        self.statuses: list[dict] = []
        self.features: list[tuple[float, np.ndarray]] = []
        self.frame = None
        self.create_subscription(String, 'grounding/status',
                                 lambda m: self.statuses.append(json.loads(m.data)), qos.STATUS)
        self.create_subscription(Float32MultiArray, 'object_detector/features',
                                 lambda m: self.features.append((time.monotonic(), np.array(m.data))), qos.COMMAND)
        self.create_subscription(Image, 'icub/camera/image_raw', self._on_image, qos.SENSOR_SUBSCRIBER)
        # One publisher for every command: a new one per command would be matched anew each time
        # (and kept until the node ends).
        self.command_publisher = self.create_publisher(String, 'grounding/command', qos.COMMAND)
        self.place_publisher = self.create_publisher(String, 'sim/object', qos.COMMAND)

    def _on_image(self, msg: Image) -> None:
        try:
            self.frame = image_to_rgb(msg).copy()
        except ImageConversionError:
            pass  # the detector reports bad frames; the demo keeps the last good one

    def spin_until(self, predicate, timeout: float):
        return spin_until(self, predicate, timeout) or None

    def place(self, tool: str, expected_features, timeout: float = 20.0, stable_for: float = 1.0) -> bool:
        return place_and_settle(self, self.features, tool, expected_features, timeout, stable_for,
                                publisher=self.place_publisher)

    def say(self, text: str, timeout: float = 60.0) -> dict | None:
        since = time.time()
        publish_string(self, 'grounding/command', text, 15.0, publisher=self.command_publisher)
        final = lambda: next((s for s in self.statuses if s['command'] == text and s['stamp'] >= since
                              and s['state'] in ('done', 'rejected')), None)
        return self.spin_until(final, timeout)


def place_and_settle(node, features, tool: str, expected, timeout: float = 20.0, stable_for: float = 1.0,
                     publisher=None) -> bool:
    """Place the tool; True once the detector has reported its features for `stable_for`
    seconds (the head turns to the tool first, and the network latches what it sees).
    `features`: the (monotonic time, features) pairs `node` collects; `publisher`: the node's
    own on sim/object, if it keeps one (else a new one is made)."""
    since = time.monotonic()
    publish_string(node, 'sim/object', tool, 15.0, publisher=publisher, node_name='icub_bridge')

    def stable():
        now = time.monotonic()
        recent = [f for t, f in features if t > max(since + 0.3, now - stable_for)]
        return (now - since > stable_for + 0.3 and len(recent) >= 3
                and all(np.array_equal(f, expected) for f in recent))
    return bool(spin_until(node, stable, timeout))


def plot_trajectory(path: Path, title: str, executed, target, target_name: str, joint_names) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    executed, target = np.asarray(executed), np.asarray(target)
    fig, axes = plt.subplots(1, 7, figsize=(17, 2.8), sharex=True)
    for j, ax in enumerate(axes):
        ax.plot(target[:, j], 'k--', label=f'trained {target_name}')
        ax.plot(executed[:, j], 'r-', label='executed')
        ax.set_title(joint_names[j], fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel('rad')
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def run_tour(client: DemoClient, pairs, dataset: dict, out: Path) -> int:
    import cv2
    trained = {s['action']: s['joints_rad'] for s in dataset['sequences'] if s['stage'] == 2}
    failures = 0
    for text, tool in pairs:
        if not client.place(tool, np.asarray(dataset['features'][tool])):
            print(f'demo: the detector did not report {tool}; is the graph running?', file=sys.stderr)
            return 2
        if client.frame is not None:
            cv2.imwrite(str(out / f'view_{tool}.png'), client.frame[:, :, ::-1])
        status = client.say(text)
        if status is None or status['state'] != 'done':
            reason = status['reason'] if status else 'no answer'
            print(f'{text!r} with {tool} on the table: rejected: {reason}')
            failures += 1
            continue
        command = parse_command(text, dataset['action_words'], dataset['object_words'])
        expected = expected_action(dataset['lexicon'], command.action_word, tool)
        picture = out / f'{text.replace(" ", "_")}_with_{tool}.png'
        plot_trajectory(picture, f'"{text}" with the {tool} in view -> {status["nearest_action"]}',
                        status['executed_rad'], trained[expected], expected, dataset['joint_names'])
        print(f'{text!r} with {tool} on the table -> the robot did {status["nearest_action"]} '
              f'(DTW {status["dtw_to_nearest"]:.3f}; to {expected}, what {command.action_word} asks of the '
              f'{tool} in this lexicon: {status["dtw"][expected]:.3f}); words out: {status["words_out"]}; '
              f'picture: {picture}')
    return 1 if failures else 0


def expected_action(lexicon: dict, action_word: str, tool: str) -> str:
    """The action the lexicon grounds `action_word` in with `tool` in view: a basic word's own
    action where the tool affords it, an abstract word's action for that tool (many-to-many
    lexicon: USE KNIFE -> CHOP, MAKE KNIFE -> SLICE; a tool may afford several actions, so the
    word, not the tool alone, decides). A word the seen tool does not afford (an incompatible
    command) expects the seen tool's action, as the paper found vision to win: the one of the
    word's class (iterative or not) where the tool affords several."""
    affords = [a for a in lexicon['actions'] if a['tool'] == tool]
    if not affords:
        raise ValueError(f'{tool!r} is no tool of the lexicon')
    named = [a for a in affords if action_word in (a['name'], a.get('abstract'))]
    if named:
        return named[0]['name']
    word = next((a for a in lexicon['actions'] if a['name'] == action_word), None)
    same_class = [a for a in affords if word is not None and a['iterative'] == word['iterative']]
    return (same_class or affords)[0]['name']


def default_tour(lexicon: dict) -> list[str]:
    """TOUR_COMMANDS commands, "WORD TOOL=TOOL": each action's basic and abstract command with
    its tool, the classes taken in turn (paper lexicon: CHOP/USE KNIFE, SLICE/MAKE SLICER, ...;
    many-to-many: CHOP/USE KNIFE, SLICE/MAKE KNIFE, ..., the words choosing for one tool)."""
    classes = [[a for a in lexicon['actions'] if a['iterative'] == it] for it in (True, False)]
    turns = [a for pair in zip(*classes) for a in pair] + [a for c in classes for a in c[min(map(len, classes)):]]
    tour = [f'{word} {a["tool"]}={a["tool"]}' for a in turns for word in (a['name'], a.get('abstract')) if word]
    return tour[:TOUR_COMMANDS]


def parse_pairs(items, dataset: dict):
    pairs = []
    for item in items:
        text, _, tool = item.partition('=')
        tool = tool.strip().upper()
        try:
            command = parse_command(text, dataset['action_words'], dataset['object_words'])
        except VerbalCommandError as err:
            raise SystemExit(f'demo: {text!r}: {err}')
        tool = tool or command.object_word
        if tool not in dataset['object_words']:
            raise SystemExit(f'demo: unknown tool {tool!r}; tools: {", ".join(dataset["object_words"])}')
        pairs.append((text, tool))
    return pairs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='grounding_demo', description=__doc__.splitlines()[0])
    parser.add_argument('pairs', nargs='*', help='"COMMAND=TOOL" (default: a tour of basic and abstract commands)')
    parser.add_argument('--out', default='out/demo')
    parser.add_argument('--dataset', default=str(paths.share_file('grounding_net', paths.DATASET)))
    parser.add_argument('--check', action='store_true', help='only check the commands and tools, start nothing')
    args = parser.parse_args(argv)
    dataset = load_dataset(args.dataset)
    pairs = parse_pairs(args.pairs or default_tour(dataset['lexicon']), dataset)
    if args.check:
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    client = DemoClient()
    try:
        return run_tour(client, pairs, dataset, out)
    finally:
        client.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
