"""The recorder as a process on a real graph: it keeps up with the camera and joint rates
(every published message is in the file), a SIGKILL leaves the file readable up to its last
chunk, and bad topics or outputs give one clear error."""
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosgraph import ROOT, NodeProcess, wait_for
from sensor_msgs.msg import Image, JointState

from icub_recorder.episode_reader import Episode
from icub_ros.images import image_msg
from icub_ros.qos import SENSOR_PUBLISHER

pytestmark = pytest.mark.graph
VENV_BIN = ROOT / '.venv' / 'bin'
JOINTS, CAMERA = '/icub/joint_states', '/icub/camera/image_raw'


class SyntheticRobot:
    """Publishes joint states at 100 Hz and 320x240 rgb8 frames at 15 Hz, as the bridge does."""

    def __init__(self, graph):
        self.graph = graph
        self.joints = graph.publisher(JointState, JOINTS, SENSOR_PUBLISHER)
        self.camera = graph.publisher(Image, CAMERA, SENSOR_PUBLISHER)
        self.frame = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
        self.published = {JOINTS: 0, CAMERA: 0}

    def run(self, seconds, stop_early=None):
        start = time.monotonic()
        while (now := time.monotonic() - start) < seconds:
            while self.published[JOINTS] < now * 100:
                msg = JointState(name=['r_shoulder_pitch'], position=[float(self.published[JOINTS])])
                msg.header.stamp = self.graph.node.get_clock().now().to_msg()
                self.joints.publish(msg)
                self.published[JOINTS] += 1
            while self.published[CAMERA] < now * 15:
                self.camera.publish(image_msg(self.frame, self.graph.node.get_clock().now().to_msg()))
                self.published[CAMERA] += 1
            if stop_early and stop_early(now):
                return
            time.sleep(0.003)


def cpu_seconds(pid) -> float:
    fields = open(f'/proc/{pid}/stat').read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def start_recorder(path, ros_env, tmp_path, *args):
    ready = tmp_path / f'{path.stem}.ready'
    process = NodeProcess('icub_record', ros_env, ['-o', str(path), '--ready-file', str(ready), *args],
                          tmp_path, name=f'recorder_{path.stem}')
    return process, ready


def recording_from_now(robot, ready) -> bool:
    """The recorder says its readers matched our writers, and our writers matched them back."""
    return wait_for(lambda: ready.exists() and robot.joints.get_subscription_count() >= 1
                    and robot.camera.get_subscription_count() >= 1, 20)


def test_every_published_message_is_recorded(graph, ros_env, tmp_path):
    robot = SyntheticRobot(graph)
    path = tmp_path / 'rates.mcap'
    recorder, ready = start_recorder(path, ros_env, tmp_path, JOINTS, CAMERA)
    assert recording_from_now(robot, ready), recorder.log()
    cpu_before = cpu_seconds(recorder.pid)
    robot.run(6.0)
    time.sleep(1.0)
    cpu = cpu_seconds(recorder.pid) - cpu_before
    assert recorder.stop() == 0, recorder.log()
    episode = Episode.open(path)
    assert episode.complete
    recorded = {topic: episode.counts[topic] for topic in (JOINTS, CAMERA)}
    print(f'\nrecorded/published over 6 s: joint states {recorded[JOINTS]}/{robot.published[JOINTS]}, '
          f'camera {recorded[CAMERA]}/{robot.published[CAMERA]}; recorder CPU {cpu:.2f} s over 7 s')
    assert recorded == robot.published
    # In order, none twice: the values the publisher counted up.
    values = [m.position[0] for _, m in episode.decoded([JOINTS])]
    assert values == [float(i) for i in range(robot.published[JOINTS])]
    with AnyReader([path]) as reader:
        assert sum(c.msgcount for c in reader.connections) == sum(robot.published.values())


def test_nothing_published_after_the_ready_file_is_missed(graph, ros_env, tmp_path):
    """Scripts start their scene when the ready file appears: it must mean matched, not only
    subscribed. The robot's writers exist first, as a running graph's do."""
    robot = SyntheticRobot(graph)
    path = tmp_path / 'from_ready.mcap'
    recorder, ready = start_recorder(path, ros_env, tmp_path, JOINTS, CAMERA)
    assert wait_for(ready.exists, 20), recorder.log()
    robot.run(2.0)
    time.sleep(0.5)
    assert recorder.stop() == 0, recorder.log()
    episode = Episode.open(path)
    assert {topic: episode.counts[topic] for topic in (JOINTS, CAMERA)} == robot.published, recorder.log()
    assert 'ready: every publisher of the 2 recorded topics is matched' in recorder.log()


def test_sigkill_leaves_the_file_readable_up_to_the_last_chunk(graph, ros_env, tmp_path):
    robot = SyntheticRobot(graph)
    path = tmp_path / 'killed.mcap'
    recorder, ready = start_recorder(path, ros_env, tmp_path, JOINTS, CAMERA, '--flush-period', '0.5')
    assert recording_from_now(robot, ready), recorder.log()
    killed = {}

    def kill_at(now):
        if now > 3.0 and not killed:
            os.kill(recorder.pid, signal.SIGKILL)
            killed.update(now=now, published=dict(robot.published))
        return now > 3.5
    robot.run(4.0, stop_early=kill_at)
    recorder.process.wait(10)
    assert recorder.process.returncode == -signal.SIGKILL
    episode = Episode.open(path)
    assert not episode.complete and 'without a footer' in episode.note
    # A chunk is closed at least every 0.5 s (1 MiB of frames fills one faster): about that
    # much of what was published before the kill is missing (a second more allowed for a
    # recorder a loaded machine kept behind), and nothing after it is there.
    for topic, rate in ((JOINTS, 100), (CAMERA, 15)):
        assert killed['published'][topic] - 1.5 * rate - 2 <= episode.counts[topic] <= killed['published'][topic]
    values = [m.position[0] for _, m in episode.decoded([JOINTS])]
    assert values == [float(i) for i in range(len(values))]  # a prefix, nothing lost inside it
    recovered = tmp_path / 'recovered.mcap'
    run = subprocess.run([VENV_BIN / 'icub_recording', 'recover', path, recovered], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with AnyReader([recovered]) as reader:  # the independent reader takes the recovered file whole
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    assert len(decoded) == episode.message_count


def test_unknown_topic_and_full_disk_are_one_clear_error(ros_context, ros_env, tmp_path):
    unknown = subprocess.run([VENV_BIN / 'icub_record', '-o', tmp_path / 'u.mcap', '/no/such/topic',
                              '--discovery-timeout', '1'], capture_output=True, text=True, timeout=60, env=ros_env)
    assert unknown.returncode == 1
    assert 'unknown topic /no/such/topic' in unknown.stderr + unknown.stdout
    full = subprocess.run([VENV_BIN / 'icub_record', '-o', '/dev/full'], capture_output=True, text=True,
                          timeout=60, env=ros_env)
    assert full.returncode == 1 and '/dev/full: disk full' in full.stderr + full.stdout
