"""A ROS 2 user's build: colcon on a copy of ros_ws, every package with its console script."""
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
COLCON = ROOT / '.venv-colcon' / 'bin' / 'colcon'
SOURCE = ROOT / 'ros_ws' / 'src'


def packages():
    return sorted(p.parent.name for p in SOURCE.glob('*/package.xml'))


def test_the_workspace_has_the_four_packages():
    assert set(packages()) >= {'icub_bridge', 'object_detector', 'head_tracker', 'grounding_net'}


@pytest.mark.skipif(not COLCON.exists(), reason='scripts/setup.sh makes .venv-colcon')
def test_colcon_builds_every_package_and_installs_its_console_script(tmp_path):
    # A copy, so the build never writes build/, install/ or log/ into the source tree.
    shutil.copytree(SOURCE, tmp_path / 'src',
                    ignore=shutil.ignore_patterns('__pycache__', '*.egg-info', 'build', 'dist'))
    result = subprocess.run(
        [str(COLCON), 'build', '--base-paths', str(tmp_path / 'src'),
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    for name in packages():
        script = tmp_path / 'install' / name / 'lib' / name / name
        assert script.is_file(), f'{name}: no console script at {script}\n{result.stdout[-2000:]}'
        assert f"'console_scripts', '{name}'" in script.read_text()
        marker = tmp_path / 'install' / name / 'share' / 'ament_index' / 'resource_index' / 'packages' / name
        assert marker.exists(), f'{name}: not registered in the ament index'
