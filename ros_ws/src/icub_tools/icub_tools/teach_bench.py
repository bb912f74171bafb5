"""Teaching measured live: two words taught to the running graph, then used and checked.

`python -m icub_tools.teach_bench [--trials N] [--old K]` (scripts/bench_teach.sh) starts
scripts/run_graph.sh --teach on a working copy of the model in a temporary teaching folder and:

1. says the trained commands (the data set's stage II and III ones, each after placing its
   tool) on the model before teaching: which are done as their own action (DTW nearest);
2. teaches LESSONS in order through word_teacher (a new action with a tool the robot knows,
   then one with a new abstract word), each timed from the teach request to the first use
   of its command done;
3. says each new command (the word with its tool, and the abstract word with it) N times:
   executed as taught when done with the taught action nearest its demonstration;
4. says the trained commands again on the model that knows both words;
5. the null: the same lessons learnt from the same recordings without rehearsal (the new
   sequences alone), renamed over the running model, and the same trials on it. The other
   null, the model before teaching, cannot run a new command at all (its words are unknown:
   rejected), so it executes 0 of them.

Paired tests (grounding_lab.stats.paired_test, Wilcoxon signed-rank, exact for ties) are
over the trained commands (before vs after; with vs without rehearsal) and over the new
commands' trials (with vs without rehearsal). One JSON line at the end; progress on stderr.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy

from grounding_lab import stats
from grounding_lab.checkpoint import read
from grounding_lab.data import load_dataset
from grounding_lab.numpy_net import model_id
from icub_graph.cli import Parser, guarded
from icub_graph.client import GraphClient, wait_for
from icub_graph.model import default_model
from icub_graph.process import GraphProcess
from icub_ros import transport

LESSONS = ({'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03]},
           {'word': 'POKE', 'tool': 'NAIL', 'target': [-0.25, 0.19, 0.06], 'iterative': True, 'abstract': 'PRESS'})
SWAP_TIMEOUT_S = 15.0


def say(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class Bench:
    def __init__(self, client: GraphClient, features: dict):
        self.client, self.features = client, features

    def trial(self, command: str, expected: str) -> tuple[bool, dict | None]:
        """Place the command's tool afresh (a command moves the tool it grasps), say it: done
        as `expected`?"""
        tool = command.split()[-1]
        why_not = self.client.place(tool, np.asarray(self.features[tool], float), 30.0)
        if why_not:
            return False, {'state': 'not placed', 'reason': why_not}
        statuses = self.client.say(command, 40.0)
        final = statuses[-1] if statuses else None
        ok = bool(final and final['state'] == 'done' and final.get('nearest_action') == expected)
        return ok, final

    def commands(self, commands, label: str) -> list[bool]:
        results = []
        for i, (command, expected) in enumerate(commands):
            ok, final = self.trial(command, expected)
            results.append(ok)
            got = final.get('nearest_action') if final and final['state'] == 'done' else (final or {}).get('state')
            say(f'{label} {i + 1}/{len(commands)}: {command!r} -> {got} ({"ok" if ok else "WRONG"})')
        return results

    def model_loaded(self, model: str, since: float) -> bool:
        """The grounding node said it runs `model` (its 'model' status) after `since`."""
        def heard():
            with self.client._lock:
                return any(s.get('state') == 'model' and s.get('model') == model
                           for heard_at, _, s in self.client.statuses if heard_at >= since)
        return bool(wait_for(heard, SWAP_TIMEOUT_S))


def new_commands(lesson: dict, abstract: str) -> list[tuple[str, str]]:
    return [(f'{lesson["word"]} {lesson["tool"]}', lesson['word']), (f'{abstract} {lesson["tool"]}', lesson['word'])]


def paired(x, y, over: str) -> dict:
    """stats.paired_test over the live robot's commands or trials (it runs one seed)."""
    return dict(stats.paired_test(x, y), test=f'Wilcoxon signed-rank, two-sided, paired over {over}')


def share(results) -> float:
    return round(float(np.mean(results)), 4) if len(results) else float('nan')


def measure(bench: Bench, working: Path, trained, trials: int) -> dict:
    from word_teacher import lesson
    out = {'lessons': []}
    before = bench.commands(trained, 'before teaching')
    datasets, taught_cmds = [], []
    for request in LESSONS:
        why_not = bench.client.place(request['tool'], np.asarray(bench.features[request['tool']], float), 30.0)
        if why_not:
            raise RuntimeError(f'{request["tool"]} not placed for its lesson: {why_not}')
        started, phases = time.monotonic(), {}

        def heard(status):
            phases.setdefault(status.get('state'), round(time.monotonic() - started, 1))
            say(f'teach {request["word"]} at {time.monotonic() - started:5.1f} s: {status.get("state")} '
                f'{status.get("step", status.get("epochs", ""))}')
        final = bench.client.teach(request, 300.0, heard)
        if not final or final['state'] != 'taught':
            raise RuntimeError(f'lesson {request["word"]} not taught: {final}')
        commands = new_commands(request, final['abstract'])
        first, first_final = bench.trial(*commands[0])
        to_first_use = time.monotonic() - started
        datasets.append(json.loads(lesson.carried(working).read_text()))
        taught_cmds += commands
        out['lessons'].append({'request': request, 'abstract': final['abstract'], 'epochs': final['epochs'],
                               'converged': final['converged'], 'learn_s': final['learn_s'],
                               'checked_right': [final.get('commands_right'), final.get('commands_checked')],
                               'teach_to_first_use_s': round(to_first_use, 1), 'first_use_as_taught': first,
                               'seconds_from_request_to': phases})
        say(f'{request["word"]}: taught, first use {to_first_use:.1f} s after the request ({first_final})')
    rehearsed = {cmd: bench.commands([(cmd, exp)] * trials, 'taught') for cmd, exp in taught_cmds}
    after = bench.commands(trained, 'after teaching')

    # The null: the same recordings learnt without rehearsal, swapped in the same way.
    blob = read(base_copy(working))
    for request, dataset in zip(LESSONS, datasets):
        blob = lesson.learn(blob, dataset, request['word'], 'best', rehearsal=False).blob
    since = time.monotonic()
    lesson.install(working, lesson.Learned(blob, 0, True, 0.0, 0.0), datasets[-1])
    if not bench.model_loaded(model_id(working), since):
        raise RuntimeError('the grounding node did not take the model learnt without rehearsal')
    without = {cmd: bench.commands([(cmd, exp)] * trials, 'without rehearsal') for cmd, exp in taught_cmds}
    after_without = bench.commands(trained, 'without rehearsal, trained')

    new_with = np.array([v for cmd, _ in taught_cmds for v in rehearsed[cmd]], float)
    new_without = np.array([v for cmd, _ in taught_cmds for v in without[cmd]], float)
    b, a, aw = (np.array(x, float) for x in (before, after, after_without))
    out.update({
        'trials_per_new_command': trials, 'trained_commands': len(trained),
        'new_as_taught': {cmd: share(v) for cmd, v in rehearsed.items()},
        'new_as_taught_all': share(new_with),
        'trained_before': share(b), 'trained_after': share(a),
        'trained_kept_share_of_before': round(float(a.sum() / max(b.sum(), 1)), 4),
        'null_before_teaching_new': 0.0,
        'null_without_rehearsal': {'new_as_taught': {cmd: share(v) for cmd, v in without.items()},
                                   'new_as_taught_all': share(new_without), 'trained': share(aw)},
        'tests': {'trained_before_vs_after': paired(b, a, 'trained commands'),
                  'trained_with_vs_without_rehearsal': paired(a, aw, 'trained commands'),
                  'new_with_vs_without_rehearsal': paired(new_with, new_without, 'trials of the new commands')},
        'wrong_trained_after': [cmd for (cmd, _), ok in zip(trained, after) if not ok]})
    return out


def base_copy(working: Path) -> Path:
    """The model before any lesson, kept beside the working copy for the null."""
    return working.with_name('base.pt')


def _main(argv=None) -> int:
    parser = Parser(prog='teach_bench', description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=10, help='trials of each new command (default 10)')
    parser.add_argument('--old', type=int, default=0, help='only the first K trained commands (default: all)')
    parser.add_argument('--log-dir', type=Path, default=None, help='graph logs (default: a temporary folder)')
    args = parser.parse_args(argv)
    if args.trials < 1 or args.old < 0:
        parser.error('--trials is at least 1 and --old at least 0')
    from word_teacher import lesson
    folder = Path(tempfile.mkdtemp(prefix='teach-bench-'))
    log_dir = args.log_dir or folder / 'logs'
    model = default_model()
    dataset = load_dataset(model.dataset)
    trained = [(f'{s["action_word"]} {s["object_word"]}', s['action']) for s in dataset['sequences']
               if s['stage'] in (2, 3)]
    trained = trained[:args.old] if args.old else trained
    started = time.monotonic()
    graph = GraphProcess({**os.environ, 'ICUB_TEACH_DIR': str(folder)}, log_dir, args=('--no-setup', '--teach'))
    transport.use_graph_profile()
    rclpy.init()
    client = None
    try:
        if not graph.wait_ready():
            say(f'teach_bench: the graph did not come up\n{graph.logs()}')
            return 1
        working = folder / 'default' / 'model.pt'
        lesson.prepare(base_copy(working), working)   # the model before any lesson, for the null
        client = GraphClient('teach_bench')
        if not client.wait_ready(60.0):
            say('teach_bench: the network did not say ready')
            return 1
        result = measure(Bench(client, dataset['features']), working, trained, args.trials)
    except RuntimeError as err:
        say(f'teach_bench: {err} (logs: {log_dir})')
        return 1
    finally:
        if client is not None:
            client.close()
        rclpy.try_shutdown()
        stop_status = graph.stop()
    result.update(crashes=graph.crashes(), restarts=graph.restarts(), stop_status=stop_status,
                  duration_s=round(time.monotonic() - started, 1))
    print(json.dumps(result))
    return 0


main = guarded(_main, 'teach_bench')

if __name__ == '__main__':
    sys.exit(main())
