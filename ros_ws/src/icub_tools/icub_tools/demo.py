"""Drive a running graph through commands and show what the robot did (scripts/demo.sh).

For each (command, tool): place the tool and wait until the detector has settled on it (the
harness's client, icub_graph.client), save what the iCub sees, say the command, wait until it
is done, then print the nearest trained action and save a picture of the executed joint
trajectory against the trained one.
    python -m icub_tools.demo --out out/demo [--model config/many_to_many.yaml] "USE KNIFE=KNIFE"
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from sensor_msgs.msg import Image

from grounding_lab.data import DatasetError, load_dataset
from grounding_net.verbal_command import VerbalCommandError, parse_command
from icub_graph.cli import Parser, UsageError, guarded
from icub_graph.client import GraphClient, command_line_client, final_state
from icub_graph.model import model_for
from icub_ros import qos, topics
from icub_ros.images import ImageConversionError, image_to_rgb

TOUR_COMMANDS = 8


class DemoClient(GraphClient):
    """The harness's client, and the camera's last good frame."""

    def __init__(self):
        super().__init__('grounding_demo')
        self.frames = self.collect(Image, topics.IMAGE, qos.SENSOR_SUBSCRIBER, keep=1)

    def frame(self):
        try:
            return image_to_rgb(self.frames[-1][1]).copy() if self.frames else None
        except ImageConversionError:
            return None  # the detector reports bad frames; the demo shows none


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
        why_not = client.place(tool, np.asarray(dataset['features'][tool]))
        if why_not:
            print(f'demo: {why_not}', file=sys.stderr)
            return 2
        frame = client.frame()
        if frame is not None:
            cv2.imwrite(str(out / f'view_{tool}.png'), frame[:, :, ::-1])
        status = final_state(client.say(text, timeout=60.0))
        if status is None or status['state'] != 'done':
            reason = status['reason'] if status else 'no answer'
            print(f'{text!r} with {tool} on the table: {status["state"] if status else "unanswered"}: {reason}')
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
            raise UsageError(f'{text!r}: {err}') from None
        tool = tool or command.object_word
        if tool not in dataset['object_words']:
            raise UsageError(f'unknown tool {tool!r}; tools: {", ".join(dataset["object_words"])}')
        pairs.append((text, tool))
    return pairs


def _main(argv=None) -> int:
    parser = Parser(prog='demo', description=__doc__.splitlines()[0])
    parser.add_argument('pairs', nargs='*', help='"COMMAND=TOOL" (default: a tour of basic and abstract commands)')
    parser.add_argument('--out', default='out/demo')
    parser.add_argument('--model', default='', help="a model's params file (its data set: the lexicon)")
    parser.add_argument('--check', action='store_true', help='only check the commands and tools, start nothing')
    args = parser.parse_args(argv)
    try:
        dataset = load_dataset(model_for(args.model).dataset)
    except DatasetError as err:
        raise UsageError(str(err)) from None
    pairs = parse_pairs(args.pairs or default_tour(dataset['lexicon']), dataset)
    if args.check:
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with command_line_client('demo', factory=DemoClient) as client:
        return run_tour(client, pairs, dataset, out)


main = guarded(_main, 'demo')

if __name__ == '__main__':
    sys.exit(main())
