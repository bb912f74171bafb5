"""scripts/demo.sh end to end: setup, model, graph, one command, what the robot did, pictures."""
import subprocess

import pytest
from rosgraph import ROOT

pytestmark = pytest.mark.graph


def test_demo_runs_one_command_and_saves_what_the_robot_saw_and_did(ros_env, tmp_path):
    import cv2
    env = dict(ros_env, DEMO_OUT=str(tmp_path / 'demo'), DEMO_LOG_DIR=str(tmp_path / 'logs'))
    result = subprocess.run(['bash', str(ROOT / 'scripts' / 'demo.sh'), 'USE KNIFE', 'KNIFE'], env=env,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "'USE KNIFE' with KNIFE on the table -> the robot did CHOP" in result.stdout, result.stdout
    assert 'graph stopped' in result.stdout
    view = cv2.imread(str(tmp_path / 'demo' / 'view_KNIFE.png'))[:, :, ::-1]
    assert view.shape == (240, 320, 3)
    red = (view[:, :, 0] > 180) & (view[:, :, 1] < 60) & (view[:, :, 2] < 60)
    assert red.sum() > 100, 'no red KNIFE in what the iCub saw'
    picture = cv2.imread(str(tmp_path / 'demo' / 'USE_KNIFE_with_KNIFE.png'))
    assert picture is not None and picture.shape[1] > 800
