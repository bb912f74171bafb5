"""Command-line manners for mistakes: a bad argument, a missing file or a file that is not what
it should be is one line naming the problem, exit status 2, and no traceback.

Every Python module with a `__main__` (ros_ws/src, sim/, scripts/) and every script in scripts/
is tried with an option it does not know, so a new command line is covered; then a table of
missing and malformed files, per command line. (argparse's usage lines may come before its one
error line; they are not counted.)
"""
from __future__ import annotations

import ast
import json
import os
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from rosgraph import ROOT, VENV_BIN

PY = str(VENV_BIN / 'python')
BOGUS = '--no-such-option'
TIMEOUT_S = 90   # each must fail at once; the limit is for a machine under load


def has_main(source: Path) -> bool:
    for node in ast.parse(source.read_text()).body:
        if isinstance(node, ast.If) and '__main__' in ast.unparse(node.test):
            return True
    return False


def main_modules() -> list[str]:
    found = []
    for package_init in sorted(list(ROOT.glob('ros_ws/src/*/*/__init__.py')) + list(ROOT.glob('sim/*/__init__.py'))):
        package = package_init.parent
        found += [f'{package.name}.{source.stem}' for source in sorted(package.glob('*.py')) if has_main(source)]
    return found


def python_scripts() -> list[str]:
    return [p.name for p in sorted((ROOT / 'scripts').glob('*.py')) if has_main(p)]


def shell_scripts() -> list[str]:
    return [p.name for p in sorted((ROOT / 'scripts').glob('*.sh')) if p.name != 'env.sh']


# Known to fail today, in files being changed elsewhere: strict, so a fix shows (then drop the mark).
KNOWN: dict[str, str] = {}
NOT_TRIED = {
    'test.sh': "pytest's own convention: a usage error exits 4",
    'bench_graph.sh': 'starts its graph before the benchmark reads its arguments',
}


def run(command: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, cwd=ROOT)


def run_preloaded(commands: list[tuple[str, ...]]) -> list[subprocess.CompletedProcess]:
    """`python ...` commands, each in a child of one Python that imported torch, scipy and the
    rest once (tests/preloaded_python.py): the project's code runs afresh in each, the
    libraries' import seconds are paid once."""
    server = subprocess.run([PY, str(ROOT / 'tests' / 'preloaded_python.py')], cwd=ROOT, capture_output=True,
                            text=True, input=json.dumps([{'argv': list(c[1:])} for c in commands]),
                            timeout=TIMEOUT_S + 30 * len(commands),
                            env={**os.environ, 'PRELOADED_TIMEOUT_S': str(TIMEOUT_S)})
    assert server.returncode == 0, server.stderr[-3000:]
    return [subprocess.CompletedProcess(list(c), r['returncode'], r['stdout'], r['stderr'])
            for c, r in zip(commands, json.loads(server.stdout))]


class Runs:
    """Every command of this file started at once, a few at a time (each waits on its imports),
    and looked up by its test."""

    def __init__(self, commands: list[tuple[str, ...]]):
        python = [c for c in commands if c[0] == PY]
        self.results = dict(zip(python, run_preloaded(python)))
        others = [c for c in commands if c[0] != PY]
        with ThreadPoolExecutor(max_workers=max(2, (os.cpu_count() or 2))) as pool:
            self.results.update(zip(others, pool.map(lambda c: run(list(c)), others)))

    def __getitem__(self, command: list[str]) -> subprocess.CompletedProcess:
        return self.results.get(tuple(command)) or run(command)


def error_lines(stderr: str) -> list[str]:
    """stderr less argparse's usage block and setup's status line."""
    lines, in_usage = [], False
    for line in stderr.splitlines():
        if line.startswith('usage:'):
            in_usage = True
            continue
        if in_usage and line.startswith(' '):
            continue
        in_usage = False
        if line.strip() and not line.startswith(('setup: ', 'pybullet build time:')):   # status, PyBullet's banner
            lines.append(line)
    return lines


def assert_one_line_error(result: subprocess.CompletedProcess, names: str | None = None):
    shown = f'exit {result.returncode}\nstdout: {result.stdout[-1500:]}\nstderr: {result.stderr[-3000:]}'
    assert 'Traceback' not in result.stdout + result.stderr, shown
    assert result.returncode == 2, shown
    lines = error_lines(result.stderr)
    assert len(lines) == 1, shown
    if names is not None:
        assert names in lines[0], shown


def mark(name, known=KNOWN):
    marks = [pytest.mark.xfail(strict=True, reason=known[name])] if name in known else []
    return pytest.param(name, marks=marks, id=name)


def module_command(module):
    return [PY, '-m', module, BOGUS]


def python_script_command(script):
    return [PY, str(ROOT / 'scripts' / script), BOGUS]


def script_command(script):
    return ['bash', str(ROOT / 'scripts' / script), BOGUS]


SCRIPTS_TRIED = [s for s in shell_scripts() if s not in NOT_TRIED]


def node_executables() -> list[str]:
    """The console scripts that start a node of icub_ros.node_main (`NAME = PKG.node:main`)."""
    found = []
    for setup in sorted(ROOT.glob('ros_ws/src/*/setup.py')):
        found += re.findall(r"'(\w+) = \w+\.node:main'", setup.read_text())
    return found


NODE_MISTAKES = {'an argument that is not a ROS argument': [BOGUS],
                 'an unknown ROS argument': ['--ros-args', BOGUS]}


@pytest.mark.parametrize('module', [mark(m) for m in main_modules()])
def test_an_unknown_option_to_a_python_module(runs, module):
    assert_one_line_error(runs[module_command(module)])


@pytest.mark.parametrize('script', [mark(s) for s in python_scripts()])
def test_an_unknown_option_to_a_python_script(runs, script):
    assert_one_line_error(runs[python_script_command(script)])


@pytest.mark.parametrize('script', [mark(s) for s in SCRIPTS_TRIED])
def test_an_unknown_option_to_a_script(runs, script):
    assert_one_line_error(runs[script_command(script)])


@pytest.mark.parametrize('mistake', sorted(NODE_MISTAKES))
@pytest.mark.parametrize('node', node_executables())
def test_a_node_refuses_what_is_not_a_ros_argument_before_it_starts(runs, node, mistake):
    assert_one_line_error(runs[[str(VENV_BIN / node), *NODE_MISTAKES[mistake]]], NODE_MISTAKES[mistake][-1])


@pytest.mark.parametrize('node', node_executables())
def test_a_node_answers_help_without_starting(runs, node):
    result = runs[[str(VENV_BIN / node), '--help']]
    assert result.returncode == 0 and result.stdout.startswith(f'{node}: ') and 'usage:' in result.stdout, result


# --- missing and malformed files ---------------------------------------------------------------
MISSING = '/nonexistent/input'


def make_bad_files(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / 'bad.json').write_text('{"format": ')
    (folder / 'bad.yaml').write_text('a: [1, 2\n')
    (folder / 'empty.yaml').write_text('x: 1\n')
    (folder / 'bad.pt').write_text('not a checkpoint')
    (folder / 'bad.mcap').write_text('not a recording')
    return folder


# (id, command with {bad} for the bad-files folder and {out} for a fresh one, what the line names)
FILE_CASES = [
    ('train: no data set', [PY, '-m', 'grounding_lab.train', '--data', MISSING + '.json', '--out', '{out}'], MISSING),
    ('train: data set not JSON', [PY, '-m', 'grounding_lab.train', '--data', '{bad}/bad.json', '--out', '{out}'],
     'not valid JSON'),
    ('evaluate: no run', [PY, '-m', 'grounding_lab.evaluate', MISSING], MISSING),
    ('export: no checkpoint', [PY, '-m', 'grounding_lab.checkpoint', 'export', MISSING + '.pt'], MISSING),
    ('export: not a checkpoint', [PY, '-m', 'grounding_lab.checkpoint', 'export', '{bad}/bad.pt'], 'bad.pt'),
    ('generalisation: no data set', [PY, '-m', 'grounding_lab.generalisation', '--data', MISSING, '--out', '{out}'],
     MISSING),
    ('generalisation: unknown split', [PY, '-m', 'grounding_lab.generalisation', '--splits', 'loo,odd', '--out',
                                       '{out}'], 'odd'),
    ('generalisation: bad folds', [PY, '-m', 'grounding_lab.generalisation', '--folds', '1-2', '--out', '{out}'],
     '1-2'),
    ('stage4: data set not JSON', [PY, '-m', 'grounding_lab.stage4', '--data', '{bad}/bad.json', '--out', '{out}'],
     'bad.json'),
    ('stage4: unknown model', [PY, '-m', 'grounding_lab.stage4', '--model', 'pbrnn', '--out', '{out}'], 'pbrnn'),
    ('stage4: unknown setting', [PY, '-m', 'grounding_lab.stage4', '--model', 'transfer:depth=2', '--out', '{out}'],
     'depth'),
    ('stage4: no seeds', [PY, '-m', 'grounding_lab.stage4', '--seeds', '0', '--out', '{out}'], '--seeds'),
    ('growth: sizes not numbers', [PY, '-m', 'grounding_lab.growth', '--sizes', '12,many', '--out', '{out}'],
     '12,many'),
    ('growth: lexicon not JSON', [PY, '-m', 'grounding_lab.growth', '--lexicon', '{bad}/bad.json', '--out',
                                  '{out}'], 'bad.json'),
    ('synthetic: no lexicon', [PY, '-m', 'grounding_lab.synthetic', '--lexicon', MISSING, '--out', '{out}/d.json'],
     MISSING),
    ('lexicon_report: no folder', [PY, '-m', 'grounding_lab.lexicon_report', MISSING], MISSING),
    ('summary: no folder', [PY, '-m', 'grounding_lab.summary', MISSING, 'default'], MISSING),
    ('dataset: no lexicon', [PY, '-m', 'icub_sim.dataset', '--lexicon', MISSING, '--output', '{out}/d.json'],
     MISSING),
    ('dataset: lexicon not JSON', [PY, '-m', 'icub_sim.dataset', '--lexicon', '{bad}/bad.json', '--output',
                                   '{out}/d.json'], 'bad.json'),
    ('recording info: no file', [str(VENV_BIN / 'icub_recording'), 'info', MISSING + '.mcap'], MISSING),
    ('recording check: not MCAP', [str(VENV_BIN / 'icub_recording'), 'check', '{bad}/bad.mcap'], 'bad.mcap'),
    ('recording recover: no file', [str(VENV_BIN / 'icub_recording'), 'recover', MISSING + '.mcap',
                                    '{out}/whole.mcap'], MISSING),
    ('replay: no file', [str(VENV_BIN / 'icub_replay'), MISSING + '.mcap'], MISSING),
    ('bench_pool: no file', [PY, '-m', 'icub_tools.bench_pool', MISSING + '.json'], MISSING),
    ('replay.sh: no file', ['bash', 'scripts/replay.sh', MISSING + '.mcap'], MISSING),
    ('view.sh: port not a number', ['bash', 'scripts/view.sh', '--port', 'eighty'], 'eighty'),
    ('generalise.sh: cap not a number', ['bash', 'scripts/generalise.sh', '--fold-epochs', 'x'], "'x'"),
    ('grown_models.sh: sizes not numbers', ['bash', 'scripts/grown_models.sh', '--sizes', 'many'], "'many'"),
    ('compose: no such model setting', [PY, '-m', 'grounding_lab.compose', '--models', 'transfer:depth=2', '--out',
                                        '{out}/models'], "'depth'"),
    ('run_graph.sh: no model file', ['bash', 'scripts/run_graph.sh', '--no-setup', '--model', MISSING + '.yaml'],
     MISSING),
    ('run_graph.sh: model not YAML', ['bash', 'scripts/run_graph.sh', '--no-setup', '--model', '{bad}/bad.yaml'],
     'bad.yaml'),
    ('run_graph.sh: model names no data set', ['bash', 'scripts/run_graph.sh', '--no-setup', '--model',
                                               '{bad}/empty.yaml'], 'empty.yaml'),
    ('run_graph.sh: no params file', ['bash', 'scripts/run_graph.sh', '--no-setup', '--params-file',
                                      MISSING + '.yaml'], MISSING),
    ('run_graph.sh: params not YAML', ['bash', 'scripts/run_graph.sh', '--no-setup', '--params-file',
                                       '{bad}/bad.yaml'], 'bad.yaml'),
    ('demo.sh: no model file', ['bash', 'scripts/demo.sh', '--model', MISSING + '.yaml'], MISSING),
    ('demo.sh: model not YAML', ['bash', 'scripts/demo.sh', '--model', '{bad}/bad.yaml'], 'bad.yaml'),
    ('ensure_model.sh: no checkpoint', ['bash', 'scripts/ensure_model.sh', MISSING + '.pt'], MISSING),
    ('ensure_model.sh: not a checkpoint', ['bash', 'scripts/ensure_model.sh', '{bad}/bad.pt'], 'bad.pt'),
    ('reproduce.sh: no data set', ['bash', 'scripts/reproduce.sh', '--data', MISSING + '.json'], MISSING),
    ('provenance: a data set that is not canonical', [PY, '-m', 'grounding_lab.provenance', 'check',
                                                      '{bad}/bad.json'], 'not a canonical data set'),
]
KNOWN_FILE_CASES: dict[str, str] = {}


def module_in_tree(command) -> bool:
    if command[:2] != [PY, '-m']:
        return True
    package, _, leaf = command[2].partition('.')
    return any(ROOT.glob(f'ros_ws/src/*/{package}/{leaf}.py')) or any(ROOT.glob(f'sim/{package}/{leaf}.py'))


def file_command(folder: Path, name: str, command: list[str]) -> tuple[list[str], Path]:
    out = folder / 'out' / name.replace(' ', '_').replace(':', '').replace('.', '_')
    out.mkdir(parents=True, exist_ok=True)
    return [part.format(bad=folder / 'bad', out=out) for part in command], out


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp('cli')
    make_bad_files(folder / 'bad')
    commands = [module_command(m) for m in main_modules()] + [python_script_command(s) for s in python_scripts()]
    commands += [script_command(s) for s in SCRIPTS_TRIED]
    commands += [[str(VENV_BIN / n), *a] for n in node_executables() for a in [*NODE_MISTAKES.values(), ['--help']]]
    commands += [file_command(folder, name, c)[0] for name, c, _ in FILE_CASES if module_in_tree(c)]
    runs = Runs([tuple(c) for c in commands])
    runs.folder = folder
    return runs


@pytest.mark.parametrize('name, command, names', [
    pytest.param(name, command, names, id=name,
                 marks=[pytest.mark.xfail(strict=True, reason=KNOWN_FILE_CASES[name])] if name in KNOWN_FILE_CASES
                 else []) for name, command, names in FILE_CASES])
def test_a_missing_or_malformed_file_is_one_line(runs, name, command, names):
    if not module_in_tree(command):
        pytest.skip(f'{command[2]} is not in this tree')
    command, out = file_command(runs.folder, name, command)
    assert_one_line_error(runs[command], names)
    assert not any(out.iterdir()), 'a failed command wrote output'
