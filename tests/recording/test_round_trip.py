"""A recorded episode of the live graph, checked by an independent reader and replayed.

One command ("USE KNIFE", the KNIFE on the table) is recorded with `icub_record
--per-command`; then:
- rosbags (not this project's code) decodes every message of every type in the file;
- the recorder kept up: joint states and camera frames recorded against those published
  (the publisher's sequence numbers) and those the test's own subscriber received;
- the camera, camera_info and joint states replayed into a fresh object detector give the
  detections and features the live detector gave;
- the executed trajectory rebuilt from the recorded joint states has the DTW figures the
  `done` status reported.
"""
import json
import subprocess
import time
from collections import Counter

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from livegraph import LiveGraph, default_checkpoint
from rosbags.highlevel import AnyReader
from rosgraph import ROOT, GraphClient, NodeProcess, wait_for
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float32MultiArray

from grounding_lab.data import load_dataset
from icub_recorder.analysis import recorded_command
from icub_recorder.episode_reader import Episode
from icub_recorder.topics import CAMERA_TOPICS
from icub_sim.robot import ARM_JOINTS

pytestmark = pytest.mark.graph
DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
COMMAND, TOOL = 'USE KNIFE', 'KNIFE'
JOINTS, CAMERA = '/icub/joint_states', '/icub/camera/image_raw'
TARGET = '/object_detector/target'


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


@pytest.fixture(scope='module')
def episode(ros_env, ros_context, tmp_path_factory):
    logs = tmp_path_factory.mktemp('logs')
    folder = tmp_path_factory.mktemp('episodes')
    graph = LiveGraph(ros_env, default_checkpoint(), logs)
    received = {JOINTS: graph.client.collect(JointState, JOINTS, keep=100000),
                CAMERA: graph.client.collect(Image, CAMERA, keep=100000)}
    recorder = None
    try:
        graph.wait_until_up()
        ready = folder / 'ready'
        recorder = NodeProcess('icub_record', ros_env, ['--per-command', '-o', str(folder), '--commands', '1',
                                                        '--ready-file', str(ready)], logs)
        assert wait_for(ready.exists, 30), recorder.log()  # its readers matched by every publisher
        graph.place(TOOL, DATASET['features'][TOOL], timeout=60)  # a loaded machine settles slowly
        done = graph.say(COMMAND)[-1]
        assert done['state'] == 'done', done
        assert wait_for(lambda: not recorder.alive(), 20), 'the recorder did not stop after the command'
        assert recorder.stop() == 0, recorder.log()
        live_targets = list(graph.client.node.get_topic_names_and_types())
    finally:
        if recorder is not None:
            recorder.stop()
        graph.close()
    files = sorted(folder.glob('*.mcap'))
    assert [f.name for f in files] == ['01_USE_KNIFE.mcap'], (files, recorder.log())
    # The replays below feed fresh nodes the scene from before the tool came: the streams
    # must have been recorded from then, not from a late discovery of the bridge's writers.
    recorded = Episode.open(files[0])
    first_ms = {t: next(recorded.messages([t])).log_time_ns // 1_000_000 for t in (*CAMERA_TOPICS, TARGET)}
    assert max(first_ms[t] for t in CAMERA_TOPICS) < first_ms[TARGET], (first_ms, recorder.log())
    return {'path': files[0], 'done': done, 'received': received, 'topics': live_targets, 'logs': logs}


def test_an_independent_reader_decodes_every_message(episode):
    path = episode['path']
    decoded = Counter()
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, _timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            decoded[connection.msgtype] += 1
            if connection.topic == '/grounding/status':
                json.loads(msg.data)
    expected_types = {'sensor_msgs/msg/JointState', 'sensor_msgs/msg/Image', 'sensor_msgs/msg/CameraInfo',
                      'std_msgs/msg/String', 'std_msgs/msg/Float32MultiArray', 'geometry_msgs/msg/PointStamped'}
    assert expected_types <= set(decoded), decoded
    assert set(types.values()) == set(decoded)  # every type that has a channel has decoded messages
    assert sum(decoded.values()) == Episode.open(path).message_count
    metadata = Episode.open(path).metadata['episode']
    assert metadata['command'] == COMMAND and metadata['outcome'] == 'done'
    assert metadata['nearest_action'] == episode['done']['nearest_action']


def test_recording_keeps_up_with_the_camera_and_joint_rates(episode):
    recorded = Episode.open(episode['path'])
    figures = {}
    for topic in (JOINTS, CAMERA):
        sequences = [m.sequence for m in recorded.messages([topic])]
        first, last = recorded.times[topic]
        span = (last - first) * 1e-9
        # The bridge is the one publisher: its sequence numbers count what it published.
        published = sequences[-1] - sequences[0] + 1
        stamps = [stamp_ns(m.header) for _, m in recorded.decoded([topic])]
        in_window = [m for _, m in episode['received'][topic] if stamps[0] <= stamp_ns(m.header) <= stamps[-1]]
        figures[topic] = dict(recorded=len(sequences), published=published, test_subscriber=len(in_window),
                              seconds=round(span, 2))
        assert len(set(sequences)) == len(sequences)
        assert len(sequences) == published, figures
        assert len(sequences) >= len(in_window)
        figures[topic]['published_hz'] = round(published / span, 1)
    print('\nrecorded/published:', json.dumps(figures))


def test_offline_dtw_from_the_file_equals_the_done_status(episode):
    done = episode['done']
    command = recorded_command(Episode.open(episode['path']), COMMAND, ARM_JOINTS)
    assert command.done['dtw'] == done['dtw']
    assert command.executed_rad.shape == (13, 7)
    np.testing.assert_allclose(command.executed_rad, np.array(done['executed_rad']), atol=1e-5 + 1e-9)
    # The rows are the very joint states the network read (by the stamps its status names),
    # not near-equal ones: a still arm's states agree to the status's rounding, and one of those
    # in place of another moved a distance across a rounding edge (PAINT 2.6047 against 2.6048).
    assert command.joint_stamps_ns == done['executed_stamps_ns']
    references = {s['action']: s['joints_rad'] for s in DATASET['sequences'] if s['stage'] == 2}
    offline = {name: round(d, 4) for name, d in command.dtw_to(references).items()}
    assert offline == done['dtw']
    assert min(offline, key=offline.get) == done['nearest_action']


def test_replayed_camera_gives_a_fresh_detector_the_same_detections(episode, ros_env):
    path = episode['path']
    recording = Episode.open(path)
    live_targets = {stamp_ns(m.header): (m.point.x, m.point.y, m.point.z)
                    for _, m in recording.decoded([TARGET])}
    live_features = [tuple(m.data) for _, m in recording.decoded(['/object_detector/features'])]
    client = GraphClient('replay_test')
    targets = client.collect(PointStamped, TARGET)
    features = client.collect(Float32MultiArray, '/object_detector/features',
                              __import__('icub_ros.qos', fromlist=['LATEST']).LATEST)
    detector = NodeProcess('object_detector', ros_env, [], episode['logs'])
    try:
        assert wait_for(lambda: client.node.count_subscribers(CAMERA) >= 1, 60), detector.log()
        # This reader must be matched with the fresh detector's writer before the first frame
        # is replayed, or the first detections go to nobody (the perception test's flake).
        assert client.wait_for_publisher(TARGET, 30), detector.log()
        assert client.wait_for_publisher('/object_detector/features', 30), detector.log()
        replay = subprocess.run([ROOT / '.venv' / 'bin' / 'icub_replay', path, '--topics', *CAMERA_TOPICS,
                                 '--wait-for-subscribers', '20'], env=ros_env, capture_output=True, text=True,
                                timeout=120)
        assert replay.returncode == 0, replay.stderr
        time.sleep(1.0)
    finally:
        detector.stop()
        client.close()
    replayed_targets = {stamp_ns(m.header): (m.point.x, m.point.y, m.point.z) for _, m in targets}
    common = set(live_targets) & set(replayed_targets)
    # The frames the live detector found a blob in, the fresh one found the same blob in
    # (all but a first frame or so, sent while the sensor-data reader was still matching).
    assert len(common) >= 0.9 * len(live_targets) - 1, (len(common), len(live_targets))
    assert all(live_targets[s] == replayed_targets[s] for s in common)
    replayed_features = [tuple(m.data) for _, m in features]
    knife = tuple(np.float32(DATASET['features'][TOOL]))
    print(f'\nreplay: {len(common)} of {len(live_targets)} frames with the same blob; features '
          f'{Counter(live_features).most_common(2)} live, {Counter(replayed_features).most_common(2)} replayed')
    assert Counter(replayed_features).most_common(1)[0][0] == knife
    assert set(replayed_features) - {()} == set(live_features[1:]) - {()}


def test_replayed_targets_give_a_fresh_tracker_the_same_first_gaze_shift(episode, ros_env):
    """The head tracker reacts to the replayed targets as it did live: its first gaze shift,
    computed from the first target and the neck pose at its stamp, is the recorded one."""
    from icub_ros.qos import COMMAND
    path = episode['path']
    recording = Episode.open(path)
    live = [list(m.position) for _, m in recording.decoded(['/icub/head/command'])]
    assert live, 'the live tracker sent no gaze shift'
    # From its first: a recording that missed the tool's first targets and the shift they
    # caused would start the fresh tracker on frames the live one ignored (it was moving).
    first = {topic: next(recording.messages([topic])).sequence for topic in ('/icub/head/command', TARGET)}
    assert first == {'/icub/head/command': 1, TARGET: 1}, f'first recorded sequence numbers: {first}'
    client = GraphClient('tracker_replay_test')
    commands = client.collect(JointState, '/icub/head/command', COMMAND)
    tracker = NodeProcess('head_tracker', ros_env, [], episode['logs'])
    try:
        assert wait_for(lambda: client.node.count_subscribers(TARGET) >= 1, 60), tracker.log()
        # The first gaze shift is sent once: it must find this reader already matched.
        assert client.wait_for_publisher('/icub/head/command', 30), tracker.log()
        replay = subprocess.run([ROOT / '.venv' / 'bin' / 'icub_replay', path, '--topics', TARGET,
                                 '/icub/joint_states', '/icub/camera/camera_info', '--wait-for-subscribers', '20'],
                                env=ros_env, capture_output=True, text=True, timeout=120)
        assert replay.returncode == 0, replay.stderr
        assert wait_for(lambda: commands, 5), tracker.log()
    finally:
        tracker.stop()
        client.close()
    np.testing.assert_allclose(commands[0][1].position, live[0], atol=1e-6)
