"""The benchmark's output contract (a tiny run; the figures themselves are in docs/perception.md)."""
import json
import subprocess
import sys

from rosgraph import ROOT


def test_benchmark_prints_one_json_line():
    run = subprocess.run([sys.executable, '-m', 'icub_tools.perception_bench', '--placements', '1',
                          '--arm-placements', '1', '--settle-spots', '0'],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.strip().splitlines()
    assert len(lines) == 1, run.stdout
    result = json.loads(lines[0])
    for key in ('exact_feature_rate', 'ms_per_frame', 'settle_s', 'frames', 'errors'):
        assert key in result
    assert result['frames'] + result['arm_occluded_frames'] == 24
    assert 0.0 <= result['exact_feature_rate'] <= 1.0 and result['ms_per_frame'] > 0
