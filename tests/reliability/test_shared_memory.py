"""A killed reader must not leave the camera stuck (docs/architecture.md, "Shared memory: a
segment with room").

A publisher of the bridge's two streams (stream_publisher.py: the joint states at 100 Hz, a
230 KB frame on every 7th) runs while readers of its joint states (the head tracker, a real
node, best effort as the network reads them) are started and killed with SIGKILL, as a crash
does, six times; this test counts the frames it hears. With Fast DDS's 512 KiB segment the
frames stopped coming for seconds, to every reader (this test without the graph's profile:
see the doc); with the profile they keep coming. That the profile is applied at all, by this
rmw, is test_transport.py's.
"""
from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest
from rosgraph import GraphClient, NodeProcess, wait_for
from sensor_msgs.msg import Image, JointState

pytestmark = pytest.mark.graph
CAMERA, JOINTS = '/icub/camera/image_raw', '/icub/joint_states'
PUBLISHER = Path(__file__).with_name('stream_publisher.py')
KILLS = 6
# A stall is near no frame at all (0-3 a second of 14). A loaded machine slows a publisher,
# not that far: a quarter of the rate before the kills, over every 2 s, is the bar.
WINDOW_S, SHARE = 2.0, 0.25


def frames_in(frames, start, end) -> int:
    return sum(start <= t < end for t, _ in list(frames))


def test_the_camera_keeps_flowing_while_readers_of_the_joint_states_are_killed(ros_env, ros_context, tmp_path):
    streams = NodeProcess(sys.executable, ros_env, [str(PUBLISHER)], tmp_path, name='stream_publisher')
    client = GraphClient('shm_test')
    frames = client.collect(Image, CAMERA, keep=100000)
    client.collect(JointState, JOINTS, keep=10)  # as the detector, the camera's reader, does
    try:
        assert wait_for(lambda: len(frames) >= 10, 60), streams.log()
        time.sleep(1.0)
        before_start = time.monotonic()
        time.sleep(4.0)
        rate_before = frames_in(frames, before_start, time.monotonic()) / 4.0
        kills_start = time.monotonic()
        for kill in range(KILLS):
            tracker = NodeProcess('head_tracker', ros_env, [], tmp_path, name=f'head_tracker_{kill}')
            subscribed = lambda: client.node.count_subscribers(JOINTS) >= 2  # noqa: E731
            assert wait_for(subscribed, 60), tracker.log()
            time.sleep(1.5)  # its reader matched and taking the stream
            os.kill(tracker.pid, signal.SIGKILL)
            tracker.process.wait(10)
            tracker.stop()
            time.sleep(1.0)
        time.sleep(4.0)
        end = time.monotonic()
        assert streams.alive(), streams.log()
    finally:
        client.close()
        streams.stop()
    windows = []
    start = kills_start
    while start + WINDOW_S <= end:
        windows.append(frames_in(frames, start, start + WINDOW_S) / WINDOW_S)
        start += WINDOW_S / 2
    print(f'\nframes before the kills {rate_before:.1f}/s; during and after them, per {WINDOW_S:g} s: '
          + ' '.join(f'{w:.1f}' for w in windows))
    assert rate_before >= 5, rate_before
    assert min(windows) >= SHARE * rate_before, (rate_before, windows)
