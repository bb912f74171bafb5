"""The viewer's benchmark, short: scripts/bench_graph.sh --viewer with one round of one command.

The real thing end to end (its own graph, the viewer node, a headless Chromium tab), so a
change that breaks the benchmark is caught here; the figures of a full run are in
docs/viewer.md. One command a condition decides nothing, so only the shape is checked."""
from __future__ import annotations

import json
import subprocess

import pytest
from rosgraph import ROOT

pytestmark = pytest.mark.graph


def test_the_viewer_benchmark_prints_one_line_with_both_conditions(ros_env, tmp_path):
    env = {**ros_env, 'BENCH_LOG_DIR': str(tmp_path)}
    result = subprocess.run(['bash', 'scripts/bench_graph.sh', '--viewer', '--rounds', '1', '--repeats', '1'],
                            cwd=ROOT, env=env, capture_output=True, text=True, timeout=400)
    assert result.returncode == 0, result.stderr[-3000:]
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1, result.stdout[-2000:]
    figures = json.loads(lines[0])
    for condition in ('viewer_off', 'viewer_on'):
        assert figures[condition]['commands_not_done'] == 0, figures
        assert figures[condition]['command_to_first_setpoint_ms']['n'] == 1
        assert figures[condition]['command_to_first_setpoint_ms_values'] == [
            figures[condition]['command_to_first_setpoint_ms']['median']]
        assert 50 < figures[condition]['joint_state_hz'] <= 101, figures  # the bridge's 100 Hz, heard
    assert figures['page_frames_hz'] > 1 and figures['viewer_cpu_percent'] > 0, figures
    steal = figures['steal_percent_by_round']
    assert len(steal['off']) == len(steal['on']) == 1 and all(0 <= v <= 100 for v in steal['off'] + steal['on'])
    # One round gives no interval, so nothing is decided.
    assert figures['verdict_within_10_percent']['joint_state_hz'] == 'undecided'
