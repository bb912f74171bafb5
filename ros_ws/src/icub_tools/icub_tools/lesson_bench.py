"""Lessons without the graph: word_teacher's own planner and lesson, the arm's path taken as its
recording (an ideal arm: what the live lesson records when the bridge tracks its set-points), on
the shipped model. Prints one JSON line: for each drawn lesson pair, the trained commands kept
and the new ones right (closed loop, nearest its demonstration by DTW), by the checked lesson
(lesson.ROUNDS rounds) and by one unchecked round, the rule before the check.

Each draw is two lessons on two tools chosen at random: a new action word with the lexicon's
abstract word for it, then an iterative one with a new abstract word (PRESS), as bench_teach.sh's
pair, at hand targets drawn in the lexicon's workspace. A lesson the teacher refuses (a word or
command taken, a path out of reach or range) is counted and skipped, as live.

    python -m icub_tools.lesson_bench [--draws 11,12,13] [--bench]
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from grounding_lab import stats
from grounding_lab.checkpoint import read
from grounding_lab.data import load_dataset
from icub_graph.cli import Parser, guarded
from icub_graph.model import default_model, ensure_checkpoint
from icub_tools.teach_bench import LESSONS

NEW_WORDS = ('WIPE', 'SCRAPE', 'DAB', 'NUDGE', 'STIR', 'FLICK', 'GRIND', 'BUFF', 'PRY', 'SWAT', 'JAB', 'LIFT')
ROBOT = 'iCubGazeboV2_7'                                 # word_teacher's default kinematics
WORKSPACE = ((-0.30, 0.10, 0.0), (-0.22, 0.22, 0.10))   # hand targets, the lexicon's frame (m)


def drawn_pairs(draw: int, tools: list[str], pairs: int = 6) -> list[list[dict]]:
    rng = np.random.default_rng(draw)
    out = []
    for i in range(pairs):
        first, second = (str(t) for t in rng.choice(tools, 2, replace=False))
        targets = [[round(float(v), 3) for v in rng.uniform(*WORKSPACE)] for _ in range(2)]
        out.append([{'word': NEW_WORDS[2 * i], 'tool': first, 'target': targets[0]},
                    {'word': NEW_WORDS[2 * i + 1], 'tool': second, 'target': targets[1], 'iterative': True,
                     'abstract': 'PRESS'}])
    return out


def taught_pair(planner, blob: dict, dataset: dict, requests: list[dict]) -> dict:
    """The pair's lessons in order; the commands right after them."""
    from word_teacher import lesson
    from word_teacher.demonstration import Recorded
    from word_teacher.request import TeachError, check_words, parse_request
    refused, rounds = [], []
    for raw in requests:
        try:
            request = check_words(parse_request(json.dumps(raw)), dataset['lexicon'])
            shown = planner.plan(request, dataset['lexicon'], blob['normalisation']['lower'],
                                 blob['normalisation']['upper'])
        except TeachError as err:
            refused.append(f'{raw["word"]} {raw["tool"]}: {err}')
            continue
        recorded = Recorded(np.vstack([shown.home, shown.setpoints]), np.arange(13) * 0.3,
                            np.asarray(dataset['features'][raw['tool']], float))
        dataset = lesson.grown_dataset(dataset, shown, recorded)
        learned = lesson.learn(blob, dataset, request.word, 'best')
        blob = learned.blob
        rounds.append(blob['extra']['stage_iv']['chosen_round'] + 1)
    return {'refused': refused, 'rounds': rounds, **commands_kept(blob, dataset)}


def commands_kept(blob: dict, dataset: dict) -> dict:
    """The trained commands right after the lessons, by the rule a lesson checks itself with."""
    import torch

    from grounding_lab.config import Config
    from grounding_lab.patterns import build_patterns
    from word_teacher.lesson import commands_right
    sequences = [s for s in dataset['sequences'] if s['stage'] in (2, 3)]
    lower, upper = (np.asarray(blob['normalisation'][k], float) for k in ('lower', 'upper'))
    config = Config.from_dict(dict(blob['config'], dtype='float64'))
    patterns = build_patterns(dataset, sequences, config, lower, upper)
    last = blob['stages'][-1]
    k = blob['seeds'].index(blob['best_seed'])
    w_in, w_out = (last[w][k:k + 1].to(torch.float64) for w in ('w_in', 'w_out'))
    right = commands_right(w_in, w_out, patterns, dataset, lower, upper)
    taught = np.array([bool(s.get('taught')) for s in sequences])
    return {'old_right': int(right[~taught].sum()), 'old': int((~taught).sum()),
            'new_right': int(right[taught].sum()), 'new': int(taught.sum()),
            'wrong': [f'{s["action_word"]} {s["object_word"]}' for s, ok in zip(sequences, right) if not ok]}


def measure(draws: list[int], bench: bool, log=print) -> dict:
    from word_teacher import lesson
    from word_teacher.demonstration import Planner
    model = default_model()
    blob, dataset = read(ensure_checkpoint(model.checkpoint, model.dataset)), load_dataset(model.dataset)
    tools = sorted({a['tool'] for a in dataset['lexicon']['actions']})
    pairs = [list(LESSONS)] if bench else [p for d in draws for p in drawn_pairs(d, tools)]
    planner, checked_rounds, out = Planner(ROBOT), lesson.ROUNDS, {}
    try:
        for name, rounds in (('checked', checked_rounds), ('one_round', 1)):
            lesson.ROUNDS, started, rows = rounds, time.perf_counter(), []
            for n, pair in enumerate(pairs, 1):
                rows.append(dict(lessons=[f'{r["word"]} {r["tool"]}' for r in pair],
                                 **taught_pair(planner, blob, dataset, pair)))
                log(f'lesson_bench: {name} {n}/{len(pairs)}: {rows[-1]["old_right"]}/{rows[-1]["old"]} kept, '
                    f'{rows[-1]["new_right"]}/{rows[-1]["new"]} new', file=sys.stderr)
            out[name] = {'pairs': rows, 'seconds': round(time.perf_counter() - started, 1),
                         **{k: sum(r[k] for r in rows) for k in ('old_right', 'old', 'new_right', 'new')}}
    finally:
        lesson.ROUNDS = checked_rounds
        planner.close()
    lessons = [r for row in out['checked']['pairs'] for r in row['rounds']]
    kept = [np.array([r['old_right'] for r in out[name]['pairs']], float) for name in ('checked', 'one_round')]
    test = 'Wilcoxon signed-rank, two-sided, paired over lesson pairs: old commands kept'
    return {'checked_vs_one_round': dict(stats.paired_test(*kept), test=test),
            'draws': [] if bench else draws, 'bench_lessons': bench, 'pairs': len(pairs),
            'lessons_learnt': len(lessons), 'lessons_refused': sum(len(r['refused']) for r in out['checked']['pairs']),
            'rounds_needed': {str(k): lessons.count(k) for k in range(1, checked_rounds + 1)}, **out}


def _main(argv=None) -> int:
    parser = Parser(prog='lesson_bench', description=__doc__.split('\n\n')[0])
    parser.add_argument('--draws', default='11,12,13', help='seeds of the random lesson pairs (default 11,12,13)')
    parser.add_argument('--bench', action='store_true', help="bench_teach.sh's two lessons instead of random ones")
    args = parser.parse_args(argv)
    try:
        draws = [int(d) for d in args.draws.split(',') if d.strip()]
    except ValueError:
        parser.error(f'--draws takes seeds separated by commas, not {args.draws!r}')
    print(json.dumps(measure(draws, args.bench)))
    return 0


main = guarded(_main, 'lesson_bench')

if __name__ == '__main__':
    sys.exit(main())
