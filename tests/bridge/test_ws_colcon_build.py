"""A ROS 2 user's build: colcon on a copy of ros_ws, every package with its console script, and
a node started from the install space that finds its data and model through the ament index."""
import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from icub_ros.graph import NODES

ROOT = Path(__file__).resolve().parents[2]
COLCON = ROOT / '.venv-colcon' / 'bin' / 'colcon'
SOURCE = ROOT / 'ros_ws' / 'src'


def packages():
    return sorted(p.parent.name for p in SOURCE.glob('*/package.xml'))


def test_the_workspace_has_the_four_node_packages():
    assert set(packages()) >= set(NODES)


@pytest.mark.skipif(not COLCON.exists(), reason='scripts/setup.sh makes .venv-colcon')
def test_colcon_builds_every_package_and_installs_its_console_script(tmp_path, ros_env):
    # A copy of the checkout's layout (the packages install ../../../data, config and
    # models), so the build never writes build/, install/ or log/ into the source tree.
    copy = tmp_path / 'checkout'
    shutil.copytree(SOURCE, copy / 'ros_ws' / 'src',
                    ignore=shutil.ignore_patterns('__pycache__', '*.egg-info', 'build', 'dist'))
    for shared in ('config', 'data', 'models'):
        shutil.copytree(SOURCE.parents[1] / shared, copy / shared)
    result = subprocess.run(
        [str(COLCON), 'build', '--base-paths', str(copy / 'ros_ws' / 'src'),
         '--build-base', str(tmp_path / 'build'), '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-4000:]
    for name in NODES:  # each node package installs its node as `ros2 run <name> <name>`
        script = tmp_path / 'install' / name / 'lib' / name / name
        assert script.is_file(), f'{name}: no console script at {script}\n{result.stdout[-2000:]}'
        assert f"'console_scripts', '{name}'" in script.read_text()
    for name in packages():
        marker = tmp_path / 'install' / name / 'share' / 'ament_index' / 'resource_index' / 'packages' / name
        assert marker.exists(), f'{name}: not registered in the ament index'

    start_grounding_net_from_the_install_space(tmp_path / 'install', ros_env, tmp_path / 'node.log')


def start_grounding_net_from_the_install_space(install: Path, env: dict, log_path: Path):
    """What `source install/setup.bash && ros2 run grounding_net grounding_net` does here: the
    install space first on the paths; the node must load the model installed under share/."""
    prefixes = sorted(str(p) for p in install.iterdir() if (p / 'share').is_dir())
    site = sorted(str(p) for p in install.glob('*/lib/python3*/site-packages'))
    env = dict(env, AMENT_PREFIX_PATH=os.pathsep.join(prefixes),
               PYTHONPATH=os.pathsep.join(site + [env.get('PYTHONPATH', '')]))
    script = install / 'grounding_net' / 'lib' / 'grounding_net' / 'grounding_net'
    python = Path(__file__).resolve().parents[2] / '.venv' / 'bin' / 'python'  # the one with rclpy
    with open(log_path, 'w') as log:
        process = subprocess.Popen([str(python), str(script)], env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            installed_model = install / 'grounding_net' / 'share' / 'grounding_net' / 'models' / 'default.pt'
            assert installed_model.is_file(), 'the shipped model is not installed under share/'
            for _ in range(600):
                if f'loaded {installed_model}' in log_path.read_text() or process.poll() is not None:
                    break
                time.sleep(0.1)
            text = log_path.read_text()
            assert f'loaded {installed_model}' in text, text
            assert f'{install}/grounding_net/share/grounding_net/data/dataset_v1.json' in text, text
        finally:
            process.send_signal(signal.SIGINT)
            code = process.wait(30)
    assert code == 0, log_path.read_text()
