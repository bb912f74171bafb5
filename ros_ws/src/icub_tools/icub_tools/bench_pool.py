"""Several runs of the viewer benchmark read as one, one JSON line.

One run of `scripts/bench_graph.sh --viewer` can leave the command latency undecided: its
median moves by tenths of a millisecond between commands, and 120 commands a condition give an
interval about 30% wide either side (docs/viewer.md). Runs made with the same settings pool:
    scripts/bench_graph.sh --viewer --rounds 6 --repeats 20 > out/viewer-bench-1.json   # and again
    python -m icub_tools.bench_pool out/viewer-bench-*.json
The commands are resampled within their run (bench_stats.pooled_ratio_interval), the joint-state
rate's rounds stay paired (every round's off phase beside its on phase), and the verdicts are
the benchmark's own (within, outside or undecided against 10%).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .bench_stats import paired_ratio_interval, pooled_ratio_interval, verdict

# What a run was measured with: runs that differ in any of these measured different things.
SETTINGS = ('command', 'on', 'duty', 'browser_niceness', 'idle_class')
LATENCY = 'command_to_first_setpoint_ms_values'


class PoolError(ValueError):
    """A file that is not one run of the viewer benchmark, or runs that do not pool."""


def read_run(path: Path) -> dict:
    """The benchmark's JSON line in `path` (the last line that parses; a log before it is
    ignored). PoolError naming the file and what it lacks."""
    try:
        lines = path.read_text().splitlines()
    except OSError as err:
        raise PoolError(f'{path}: {err.strerror or err}') from err
    for line in reversed(lines):
        try:
            run = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(run, dict):
            break
    else:
        raise PoolError(f'{path}: no JSON line (the output of scripts/bench_graph.sh --viewer)')
    for condition in ('viewer_off', 'viewer_on'):
        figures = run.get(condition)
        if not isinstance(figures, dict) or LATENCY not in figures:
            raise PoolError(f'{path}: no {condition}.{LATENCY} (a run of the viewer benchmark from '
                            'before 19 Dec 2026 kept only the median; run it again)')
        if not _positive_numbers(figures[LATENCY]):
            raise PoolError(f'{path}: {condition}.{LATENCY} is not a list of latencies (ms, above 0)')
    rounds = run.get('joint_state_hz_by_round')
    if not (isinstance(rounds, dict) and _positive_numbers(rounds.get('off')) and _positive_numbers(rounds.get('on'))
            and len(rounds['off']) == len(rounds['on'])):
        raise PoolError(f'{path}: no joint_state_hz_by_round with as many rates (Hz, above 0) on as off')
    return run


def _positive_numbers(values) -> bool:
    """A non-empty list of finite numbers above 0."""
    return (isinstance(values, list) and len(values) > 0
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) and 0 < v < float('inf') for v in values))


def pool(runs: list[dict], names: list[str]) -> dict:
    """The pooled figures of `runs` (read_run's); PoolError if their settings differ."""
    first = {key: runs[0][key] for key in SETTINGS if key in runs[0]}
    for run, name in zip(runs[1:], names[1:]):
        differ = [key for key in SETTINGS if run.get(key) != runs[0].get(key)]
        if differ:
            raise PoolError(f'{name} was measured with other settings than {names[0]} ('
                            + ', '.join(f'{key} {run.get(key)!r} against {runs[0].get(key)!r}' for key in differ)
                            + '): they do not pool')
    latency = {condition: [run[f'viewer_{condition}'][LATENCY] for run in runs] for condition in ('off', 'on')}
    rates = {condition: [rate for run in runs for rate in run['joint_state_hz_by_round'][condition]]
             for condition in ('off', 'on')}
    every = {condition: np.concatenate([np.asarray(v, dtype=float) for v in latency[condition]])
             for condition in latency}
    medians = {condition: round(float(np.median(every[condition])), 3) for condition in every}
    intervals = {
        'joint_state_hz': paired_ratio_interval(rates['on'], rates['off']),
        'command_to_first_setpoint_ms_median': pooled_ratio_interval(latency['on'], latency['off']),
    }
    return {
        'runs': len(runs), 'files': names, **first,
        'rounds': len(rates['off']), 'commands_per_condition': {c: int(every[c].size) for c in every},
        'joint_state_hz': {c: round(float(np.mean(rates[c])), 2) for c in rates},
        'command_to_first_setpoint_ms_median': medians,
        'on_over_off': {
            'joint_state_hz': round(float(np.mean(np.asarray(rates['on']) / np.asarray(rates['off']))), 3),
            'command_to_first_setpoint_ms_median': round(medians['on'] / medians['off'], 3),
        },
        'on_over_off_95ci': intervals,
        'verdict_within_10_percent': {key: verdict(interval) for key, interval in intervals.items()},
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='python -m icub_tools.bench_pool', description=__doc__.splitlines()[0])
    parser.add_argument('files', nargs='+', type=Path, help="the benchmark's outputs, one run each")
    args = parser.parse_args(argv)
    try:
        runs = [read_run(path) for path in args.files]
        print(json.dumps(pool(runs, [str(path) for path in args.files])))
    except PoolError as err:
        print(f'icub_tools.bench_pool: {err}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
