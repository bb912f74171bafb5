"""Every shell example in README.md and docs/*.md runs.

The examples are read from the docs as they are when the tests run (every ```bash block, a
command a line, backslash continuations joined, comments and [optional] parts dropped), so a new
example is tried without an edit here. How each kind of command is tried is the table HOW below:
in full where it is short (the recording tools on a small recording made here, an evaluation of
a quickly trained run), in a quick mode, or with --help where it needs a running graph, trains
for minutes, or writes into the checkout (every script answers --help from its header before
any setup or start). A command the table does not know fails, naming the doc and line.
The many-to-many demo of README.md runs to its end (marked `graph`: it starts the nodes).
"""
from __future__ import annotations

import re
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import pytest
from rosgraph import ROOT, VENV_BIN

DOCS = [ROOT / 'README.md', *sorted((ROOT / 'docs').glob('*.md'))]
FENCE = re.compile(r'^```(?:bash|sh|shell|console)[ \t]*\n(.*?)^```', re.S | re.M)
MANY_TO_MANY_DEMO = 'scripts/demo.sh --model config/many_to_many.yaml "MAKE KNIFE" KNIFE'


@dataclass(frozen=True)
class Example:
    doc: str
    line: int
    text: str
    argv: tuple[str, ...]

    @property
    def program(self) -> str:
        """What runs: scripts/X.sh, scripts/X.py, a .venv/bin command, or the first word."""
        argv = list(self.argv)
        if argv[0] == 'bash' and len(argv) > 1:
            argv = argv[1:]
        if argv[0] in ('.venv/bin/python', 'python') and len(argv) > 2 and argv[1] == '-m':
            return f'python -m {argv[2]}'
        if argv[0] in ('.venv/bin/python', 'python') and len(argv) > 1 and argv[1].endswith('.py'):
            argv = argv[1:]
        return argv[0].removeprefix('.venv/bin/')

    @property
    def args(self) -> list[str]:
        argv = list(self.argv)
        if self.program.startswith('python -m '):
            return argv[argv.index('-m') + 2:]
        start = argv.index(next(a for a in argv if a.removeprefix('.venv/bin/') == self.program)) + 1
        return argv[start:]

    @property
    def id(self) -> str:
        return f'{self.doc}:{self.line}:{" ".join(self.argv)[:60]}'


def without_optional(words: list[str]) -> list[str]:
    """[--rate 0.5], [-o FILE.mcap], [--topics TOPIC ...] and a bare ... are a reader's choices."""
    kept, depth = [], 0
    for word in words:
        if word.startswith('['):
            depth += word.count('[')
        if depth == 0 and word != '...':
            kept.append(word)
        if depth:
            depth -= word.count(']')
    return kept


def examples() -> list[Example]:
    found = []
    for doc in DOCS:
        text = doc.read_text()
        for block in FENCE.finditer(text):
            first_line = text[:block.start(1)].count('\n') + 1
            lines = block.group(1).splitlines()
            number = 0
            while number < len(lines):
                start, command = number, lines[number]
                while command.rstrip().endswith('\\') and number + 1 < len(lines):
                    number += 1
                    command = command.rstrip()[:-1] + ' ' + lines[number].strip()
                number += 1
                words = without_optional(shlex.split(command, comments=True))
                if words:
                    found.append(Example(str(doc.relative_to(ROOT)), first_line + start, command.strip(),
                                         tuple(words)))
    return found


# --- how each kind of command is tried -----------------------------------------------------------
HELP = 'help'          # the example's own words and --help: the script answers from its header
FULL = 'full'          # as written, on the files made here
QUICK = 'quick'        # a quick mode (fewer seeds and epochs)
DEMO = 'demo'          # the README's many-to-many demo: test_the_many_to_many_demo_runs_to_its_end
NEEDS_ROS2 = 'ros2'    # the ROS 2 CLI of a full ROS 2 install

HOW = {
    'scripts/demo.sh': HELP,              # a graph and 8 commands; the many-to-many one: DEMO
    'scripts/test.sh': HELP,              # the whole suite
    'scripts/run_graph.sh': HELP,         # runs until Ctrl-C
    'scripts/place.sh': HELP,             # need a running graph
    'scripts/say.sh': HELP,
    'scripts/teach.sh': HELP,
    'scripts/view.sh': HELP,
    'scripts/record.sh': HELP,
    'scripts/make_dataset.sh': HELP,      # writes data/ (its own tests: tests/dataset)
    'scripts/reproduce.sh': HELP,         # minutes (--quick) to hours
    'scripts/generalise.sh': HELP,
    'scripts/grown_models.sh': HELP,      # hours; its --quick: tests/lexicon/test_models_sweep_quick.py
    'scripts/bench_train.sh': HELP,       # benchmarks: minutes each
    'scripts/bench_perception.sh': HELP,
    'scripts/bench_graph.sh': HELP,
    'scripts/bench_teach.sh': HELP,
    'scripts/bench_bridge.py': HELP,
    'object_detector': HELP,              # a node: it would run until stopped
    'scripts/replay.sh': FULL,
    'icub_recording': FULL,
    'grounding_evaluate': FULL,
    'grounding_train': QUICK,
    'ros2': NEEDS_ROS2,
}
# Placeholders and files of the examples, made here (under the test's folder).
RECORDING_NAMES = ('knife.mcap', 'FILE.mcap', 'out/demo/recordings/01_CHOP_KNIFE.mcap')
KILLED_NAMES = ('killed.mcap',)
RUN_NAMES = ('runs/NAME',)


def how(example: Example) -> str:
    if example.text.split('#')[0].strip() == MANY_TO_MANY_DEMO:
        return DEMO
    if example.program.startswith('python -m '):
        return HOW.get(example.program, HELP)   # a module's argparse answers --help before any work
    return HOW.get(example.program, '')


EXAMPLES = examples()


def test_the_docs_have_examples_and_the_readme_s_demo_is_among_them():
    assert len(EXAMPLES) >= 10, EXAMPLES
    assert any(how(e) == DEMO and e.doc == 'README.md' for e in EXAMPLES), 'the many-to-many demo example is gone'


@pytest.mark.parametrize('example', EXAMPLES, ids=lambda e: e.id)
def test_every_example_is_a_command_this_file_knows_how_to_try(example):
    assert how(example), (f'{example.doc}:{example.line}: "{example.text}": say in HOW (tests/test_examples.py) '
                          'how to try it')


# --- the files the full examples work on --------------------------------------------------------

def write_recording(path: Path, seconds: float = 0.5) -> None:
    """A small recording of the camera, its info and the joint states, as the recorder writes."""
    from mcap_ros2._dynamic import serialize_dynamic
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from icub_recorder.episode_writer import EpisodeWriter
    from icub_recorder.schemas import ros2msg_schema
    from icub_ros.topics import GRAPH_TOPICS

    def plain(value):
        if hasattr(value, 'get_fields_and_field_types'):
            return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
        if hasattr(value, 'typecode') and value.typecode == 'B':
            return bytes(value)
        if hasattr(value, 'tolist'):
            return value.tolist()
        if isinstance(value, (list, tuple)) or hasattr(value, '__array__'):
            return [plain(v) for v in value]
        return value

    def cdr(type_name, msg):
        return serialize_dynamic(type_name, ros2msg_schema(type_name))[type_name](plain(msg))

    image = Image(height=2, width=2, encoding='rgb8', step=6, data=bytes(range(12)))
    info = CameraInfo(width=320, height=240, distortion_model='plumb_bob', d=[0.0] * 5)
    joints = JointState(name=['r_shoulder_pitch', 'neck_yaw'], position=[0.25, -0.5], velocity=[0.0, 0.0])
    messages = [('/icub/camera/image_raw', image), ('/icub/camera/camera_info', info), ('/icub/joint_states', joints)]
    writer = EpisodeWriter.create(path, chunk_size=4096)
    for topic, _ in messages:
        writer.add_channel(topic, GRAPH_TOPICS[topic])
    t = 1_000_000_000
    while t < 1_000_000_000 + seconds * 1e9:
        for topic, msg in messages:
            writer.write(topic, cdr(GRAPH_TOPICS[topic], msg), t, t)
        t += 50_000_000
    writer.close({'episode': {'command': 'CHOP KNIFE', 'outcome': 'done'}})


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    """Where the full examples run: the example's files (placeholders) made here."""
    folder = tmp_path_factory.mktemp('examples')
    recording = folder / 'recording.mcap'
    write_recording(recording)
    files = {}
    for name in RECORDING_NAMES:
        files[name] = folder / 'files' / name
        files[name].parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(recording, files[name])
    for name in KILLED_NAMES:   # a recorder killed mid-file: no summary, no footer
        data = recording.read_bytes()
        files[name] = folder / 'files' / name
        files[name].write_bytes(data[:len(data) * 2 // 3])
    files['whole.mcap'] = folder / 'files' / 'whole.mcap'
    for name in RUN_NAMES:
        files[name] = folder / 'files' / name
    return folder, files


def run(argv: list[str], timeout: float, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=timeout, **kw)


def assert_ran(example: Example, result: subprocess.CompletedProcess):
    assert result.returncode == 0, (f'{example.doc}:{example.line}: "{example.text}" exited {result.returncode}\n'
                                    f'{result.stdout[-2000:]}\n{result.stderr[-3000:]}')
    assert 'Traceback' not in result.stderr, result.stderr[-3000:]


def program_path(example: Example) -> list[str]:
    argv = list(example.argv)
    if argv[0] == 'bash':
        argv = argv[1:]
    if example.program.startswith('python -m '):
        return [str(VENV_BIN / 'python'), '-m', example.program.split()[-1]]
    if argv[0] in ('.venv/bin/python', 'python'):
        return [str(VENV_BIN / 'python'), str(ROOT / argv[1])]
    if argv[0].startswith('scripts/'):
        return ['bash', str(ROOT / argv[0])]
    return [str(VENV_BIN / example.program) if (VENV_BIN / example.program).exists() else example.program]


@pytest.mark.parametrize('example', [e for e in EXAMPLES if how(e) == HELP], ids=lambda e: e.id)
def test_an_example_that_needs_a_graph_or_long_runs_answers_help(example):
    args = [a for a in example.args if a != '&']
    stamp = ROOT / '.venv' / '.setup-stamp'
    before = stamp.stat().st_mtime_ns if stamp.exists() else None
    result = run([*program_path(example), *args, '--help'], timeout=60)
    assert_ran(example, result)
    assert result.stdout.strip(), f'{example.text}: no help printed'
    assert (stamp.stat().st_mtime_ns if stamp.exists() else None) == before, f'{example.text} ran setup first'


@pytest.mark.parametrize('example', [e for e in EXAMPLES if how(e) == NEEDS_ROS2], ids=lambda e: e.id)
def test_an_example_of_the_ros2_cli(example):
    if shutil.which('ros2') is None:
        pytest.skip('the ros2 command line comes with a full ROS 2 install; the venv has rclpy only')
    result = run([*example.argv[:2], '--help'], timeout=60)
    assert_ran(example, result)


@pytest.fixture(scope='module')
def trained_run(workspace):
    """runs/NAME of the docs: grounding_train's example in its quick form (1 seed, 3 epochs)."""
    _, files = workspace
    out = files['runs/NAME']
    if not (out / 'checkpoint.pt').exists():
        result = run([str(VENV_BIN / 'grounding_train'), '--preset', 'default', '--seeds', '1', '--max-epochs', '3',
                      '--quiet', '--out', str(out)], timeout=300)
        assert result.returncode == 0, result.stderr[-3000:]
    return out


def quick(argv: list[str], out_dir: Path) -> list[str]:
    """grounding_train's example at 1 seed and 3 epochs a stage, into a folder of the test's."""
    out, skip = [], False
    for word in argv:
        if skip:
            skip = False
            continue
        if word in ('--seeds', '--max-epochs', '--threads', '--out'):
            skip = True
            continue
        out.append(word)
    return out + ['--seeds', '1', '--max-epochs', '3', '--quiet', '--out', str(out_dir)]


@pytest.mark.parametrize('example', [e for e in EXAMPLES if how(e) in (FULL, QUICK)], ids=lambda e: e.id)
def test_a_short_example_runs_in_full(example, workspace, trained_run):
    """The files an example names are made here (a missing one fails the run, naming it)."""
    folder, files = workspace
    args = [str(files[a]) if a in files else a for a in example.args]
    if how(example) == QUICK:
        args = quick(args, folder / 'quick' / f'{example.doc.replace("/", "_")}_{example.line}')
    result = run([*program_path(example), *args], timeout=300)
    assert_ran(example, result)
    if example.program == 'icub_recording' and example.args[0] == 'recover':
        assert files['whole.mcap'].stat().st_size > 0


@pytest.mark.graph
def test_the_many_to_many_demo_runs_to_its_end(ros_env, tmp_path):
    """README.md's `scripts/demo.sh --model config/many_to_many.yaml "MAKE KNIFE" KNIFE`: the graph
    starts with the many-to-many model, the command is carried out and answered, the graph stops."""
    demo = [e for e in EXAMPLES if how(e) == DEMO]
    assert demo, 'the many-to-many demo example is gone from the docs'
    env = {**ros_env, 'DEMO_OUT': str(tmp_path / 'demo'), 'DEMO_LOG_DIR': str(tmp_path / 'logs')}
    result = run(['bash', str(ROOT / 'scripts' / 'demo.sh'), *demo[0].argv[1:]], timeout=420, env=env)
    shown = f'{result.stdout[-3000:]}\n{result.stderr[-3000:]}'
    assert result.returncode == 0, shown
    assert 'Traceback' not in result.stdout + result.stderr, shown
    line = next((x for x in result.stdout.splitlines() if x.startswith("'MAKE KNIFE' with KNIFE")), '')
    assert 'the robot did' in line and 'words out: MAKE KNIFE' in line, shown
    assert result.stdout.rstrip().endswith('demo: graph stopped'), shown
    assert list((tmp_path / 'demo').glob('MAKE_KNIFE*.png')), 'no picture of the command'
