"""Pooling runs of the viewer benchmark (icub_viewer/bench_pool.py), without a graph: files
written as the benchmark writes them."""
import json

import numpy as np
import pytest

from icub_tools import bench_pool

RNG = np.random.default_rng(11)


def run_file(tmp_path, name, on_scale=1.0, **settings):
    off = sorted(RNG.lognormal(np.log(0.8), 0.3, 80).round(3).tolist())
    on = sorted((np.asarray(off) * on_scale).round(3).tolist())
    run = {'command': 'USE KNIFE', 'on': 'viewer', 'browser_niceness': 0, 'idle_class': False, **settings,
           'viewer_off': {'command_to_first_setpoint_ms_values': off},
           'viewer_on': {'command_to_first_setpoint_ms_values': on},
           'joint_state_hz_by_round': {'off': [99.9, 100.0, 99.8, 99.9], 'on': [99.9, 99.9, 99.8, 100.0]}}
    path = tmp_path / name
    path.write_text('setup: .venv is up to date\n' + json.dumps(run) + '\n')
    return path


def test_runs_pool_into_one_line_with_verdicts(tmp_path, capsys):
    files = [run_file(tmp_path, f'run{i}.json') for i in range(3)]
    assert bench_pool.main([str(f) for f in files]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures['runs'] == 3 and figures['rounds'] == 12
    assert figures['commands_per_condition'] == {'off': 240, 'on': 240}
    assert figures['on_over_off']['command_to_first_setpoint_ms_median'] == 1.0
    assert figures['verdict_within_10_percent'] == {'joint_state_hz': 'within',
                                                   'command_to_first_setpoint_ms_median': 'within'}


def test_a_slower_viewer_is_outside(tmp_path):
    runs = [bench_pool.read_run(run_file(tmp_path, f'run{i}.json', on_scale=1.5)) for i in range(2)]
    figures = bench_pool.pool(runs, ['a', 'b'])
    assert figures['verdict_within_10_percent']['command_to_first_setpoint_ms_median'] == 'outside'


def test_runs_with_other_settings_do_not_pool(tmp_path, capsys):
    a = run_file(tmp_path, 'a.json')
    b = run_file(tmp_path, 'b.json', on='node')
    assert bench_pool.main([str(a), str(b)]) == 2
    err = capsys.readouterr().err
    assert "b.json was measured with other settings" in err and "on 'node' against 'viewer'" in err


@pytest.mark.parametrize('text, why', [
    ('', 'no JSON line'),
    ('not json at all\n', 'no JSON line'),
    (json.dumps({'viewer_off': {'command_to_first_setpoint_ms': {'median': 1.0}}}), 'kept only the median'),
    (json.dumps({'viewer_off': 3}), 'kept only the median'),
    (json.dumps({'viewer_off': {'command_to_first_setpoint_ms_values': [0.8, 'x']},
                 'viewer_on': {'command_to_first_setpoint_ms_values': [0.9]}}), 'is not a list of latencies'),
    (json.dumps({'viewer_off': {'command_to_first_setpoint_ms_values': [0.8]},
                 'viewer_on': {'command_to_first_setpoint_ms_values': [0.9]},
                 'joint_state_hz_by_round': {'off': [99.0, 98.0], 'on': [99.0]}}), 'as many rates'),
])
def test_a_file_that_is_not_a_run_is_named_with_what_it_lacks(tmp_path, capsys, text, why):
    path = tmp_path / 'bad.json'
    path.write_text(text)
    assert bench_pool.main([str(run_file(tmp_path, 'good.json')), str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and why in err


def test_a_missing_file_is_named(tmp_path, capsys):
    assert bench_pool.main([str(tmp_path / 'none.json')]) == 2
    assert 'none.json' in capsys.readouterr().err
