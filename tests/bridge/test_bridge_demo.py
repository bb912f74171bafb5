"""scripts/demo.sh end to end: it writes a frame of the table with the KNIFE on it."""
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.graph


def test_demo_writes_a_frame_with_the_knife(ros_env, tmp_path):
    import cv2
    frame = tmp_path / 'frame.png'
    env = dict(ros_env, DEMO_LOG_DIR=str(tmp_path / 'logs'))
    result = subprocess.run(['bash', str(ROOT / 'scripts' / 'demo.sh'), str(frame)], env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert 'bridge stopped' in result.stdout
    image = cv2.imread(str(frame))[:, :, ::-1]
    assert image.shape == (240, 320, 3)
    red = (image[:, :, 0] > 180) & (image[:, :, 1] < 60) & (image[:, :, 2] < 60)
    assert red.sum() > 100, 'no red KNIFE in the demo frame'
    table = np.abs(image.astype(int) - image[-1, 0]).sum(axis=2) < 30
    assert table.mean() > 0.5, 'the table does not fill the view'
