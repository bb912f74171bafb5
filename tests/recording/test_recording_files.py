"""The recording file format without a graph: schemas, writing, reading back with rosbags
(an independent reader), and every bad input the issue lists."""
import array
import struct
import subprocess

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_types_from_msg
from rosgraph import ROOT
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float32MultiArray, String

from icub_recorder.episode_reader import Episode
from icub_recorder.episode_writer import EpisodeWriter, RecordingError
from icub_recorder.outcome import OutcomeTracker
from icub_recorder.schedule import ReplayTiming, parse_offered_qos, pass_length_ns
from icub_recorder.schemas import SchemaError, message_class, ros2msg_schema
from icub_recorder.topics import OfferedQos, not_ready_for, qos_metadata, subscription_qos
from icub_ros.topics import GRAPH_TOPICS, graph_topics

VENV_BIN = ROOT / '.venv' / 'bin'


def plain(value):
    """An rclpy message as dicts and lists, what mcap_ros2's CDR encoder takes."""
    if hasattr(value, 'get_fields_and_field_types'):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, array.array) and value.typecode == 'B':
        return bytes(value)
    if isinstance(value, (np.ndarray, array.array, list, tuple)):
        return [plain(v.item() if hasattr(v, 'item') else v) for v in value]
    return value


def cdr(type_name, msg) -> bytes:
    """CDR bytes from mcap_ros2's encoder and our schema. (rclpy's serialize_message leaves
    stray bytes after the message, which strict readers such as rosbags refuse; the graph's
    wire bytes, which the recorder stores, have none.)"""
    return serialize_dynamic(type_name, ros2msg_schema(type_name))[type_name](plain(msg))


def sample_messages():
    """One message of every type the graph publishes, with distinctive values."""
    joints = JointState(name=['r_shoulder_pitch', 'neck_yaw'], position=[0.25, -1.5], velocity=[0.1, 0.0])
    joints.header.stamp.sec, joints.header.stamp.nanosec = 12, 345
    image = Image(height=2, width=3, encoding='rgb8', step=9, data=bytes(range(18)))
    info = CameraInfo(width=320, height=240, distortion_model='plumb_bob', d=[0.0] * 5)
    info.k = [200.0, 0.0, 160.0, 0.0, 200.0, 120.0, 0.0, 0.0, 1.0]
    target = PointStamped()
    target.point.x, target.point.z = 160.5, 900.0
    return [('/icub/joint_states', joints), ('/icub/camera/image_raw', image),
            ('/icub/camera/camera_info', info), ('/object_detector/target', target),
            ('/object_detector/features', Float32MultiArray(data=[1.0, 0.0, 0.5])),
            ('/grounding/status', String(data='{"state": "done", "command": "USE KNIFE"}'))]


def write_episode(path, repeats=50, chunk_size=4096):
    writer = EpisodeWriter.create(path, chunk_size=chunk_size)
    messages = sample_messages()
    for topic, msg in messages:
        writer.add_channel(topic, GRAPH_TOPICS[topic])
    t = 1_000_000_000
    for _ in range(repeats):
        for topic, msg in messages:
            t += 10_000_000
            writer.write(topic, cdr(GRAPH_TOPICS[topic], msg), t, t - 1000)
    return writer, messages


def test_every_graph_type_has_a_schema_rosbags_parses():
    for topic, type_name in GRAPH_TOPICS.items():
        types = get_types_from_msg(ros2msg_schema(type_name), type_name)
        assert type_name in types, topic
    header = ros2msg_schema('sensor_msgs/msg/Image')
    assert 'MSG: std_msgs/msg/Header' in header and 'MSG: builtin_interfaces/msg/Time' in header


def test_unknown_type_is_a_clear_schema_error():
    with pytest.raises(SchemaError, match='no definition of sensor_msgs/msg/NoSuchThing'):
        ros2msg_schema('sensor_msgs/msg/NoSuchThing')
    with pytest.raises(SchemaError, match='not installed'):
        message_class('nosuch_msgs/msg/Thing')


def test_rosbags_decodes_every_message_as_written(tmp_path):
    path = tmp_path / 'episode.mcap'
    writer, messages = write_episode(path)
    writer.close({'episode': {'command': 'USE KNIFE', 'outcome': 'done'}})
    expected = {topic: msg for topic, msg in messages}
    seen = {}
    with AnyReader([path]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {t: GRAPH_TOPICS[t] for t in expected}
        for connection, _timestamp, raw in reader.messages():
            decoded = reader.deserialize(raw, connection.msgtype)
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
            original = expected[connection.topic]
            if connection.topic == '/icub/joint_states':
                assert list(decoded.name) == list(original.name)
                np.testing.assert_array_equal(decoded.position, original.position)
                assert (decoded.header.stamp.sec, decoded.header.stamp.nanosec) == (12, 345)
            elif connection.topic == '/icub/camera/image_raw':
                assert bytes(decoded.data) == bytes(original.data) and decoded.encoding == 'rgb8'
            elif connection.topic == '/icub/camera/camera_info':
                np.testing.assert_array_equal(decoded.k, original.k)
            elif connection.topic == '/object_detector/features':
                np.testing.assert_array_equal(decoded.data, np.float32([1.0, 0.0, 0.5]))
            elif connection.topic == '/grounding/status':
                assert decoded.data == original.data
            elif connection.topic == '/object_detector/target':
                assert (decoded.point.x, decoded.point.z) == (160.5, 900.0)
    assert seen == {topic: 50 for topic in expected}
    episode = Episode.open(path)
    assert episode.complete and episode.metadata['episode'] == {'command': 'USE KNIFE', 'outcome': 'done'}


def test_our_reader_and_mcap_ros2_agree(tmp_path):
    path = tmp_path / 'episode.mcap'
    writer, _ = write_episode(path, repeats=3)
    writer.close()
    episode = Episode.open(path)
    decoded = list(episode.decoded(['/icub/joint_states']))
    assert len(decoded) == 3 and list(decoded[0][1].position) == [0.25, -1.5]


def test_killed_writer_leaves_the_complete_chunks_readable(tmp_path):
    """What a SIGKILL leaves: no summary, no footer, maybe half a chunk."""
    path = tmp_path / 'killed.mcap'
    writer, _ = write_episode(path, repeats=40, chunk_size=2048)
    writer.flush()
    flushed = writer.message_count
    size = path.stat().st_size
    # A chunk the kill cut in half: only its first bytes reached the disk.
    with open(path, 'ab') as f:
        f.write(struct.pack('<BQ', 0x06, 5000) + b'\0' * 100)
    episode = Episode.open(path)
    assert not episode.complete and 'without a footer' in episode.note and str(path) in episode.note
    assert episode.message_count == flushed and episode.readable_bytes == size
    assert len(list(episode.messages())) == flushed
    recovered = tmp_path / 'recovered.mcap'
    run = subprocess.run([VENV_BIN / 'icub_recording', 'recover', path, recovered], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    with AnyReader([recovered]) as reader:
        assert sum(1 for _ in reader.messages()) == flushed


def replay_error(path, *args):
    run = subprocess.run([VENV_BIN / 'icub_replay', str(path), *args], capture_output=True, text=True, timeout=60)
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    return run.returncode, lines, run.stdout


@pytest.mark.parametrize('case, problem', [
    ('empty', 'empty file'),
    ('text', 'not an MCAP file'),
    ('header_cut', 'truncated: the file ends inside its MCAP header'),
    ('corrupt_chunk', 'corrupt at byte'),
    ('unknown_topic', 'unknown topic /icub/nope'),
    ('no_schema', 'has no schema'),
    ('missing', 'cannot read: No such file'),
])
def test_bad_recordings_give_one_error_naming_the_file(tmp_path, case, problem):
    path = tmp_path / f'{case}.mcap'
    args = []
    if case == 'empty':
        path.write_bytes(b'')
    elif case == 'text':
        path.write_text('hello, not a recording\n')
    elif case in ('header_cut', 'corrupt_chunk', 'unknown_topic'):
        writer, _ = write_episode(path, repeats=20)
        writer.close()
        data = bytearray(path.read_bytes())
        if case == 'header_cut':
            data = data[:12]
        elif case == 'corrupt_chunk':
            data[3000:3040] = b'\xff' * 40  # inside the first chunk: its CRC no longer matches
        else:
            args = ['--topics', '/icub/nope']
        path.write_bytes(bytes(data))
    elif case == 'no_schema':
        with open(path, 'wb') as f:
            writer = Writer(f)
            writer.start(profile='ros2')
            channel = writer.register_channel('/grounding/status', 'cdr', 0)
            writer.add_message(channel, 1, serialize_message(String(data='x')), 1)
            writer.finish()
    code, lines, stdout = replay_error(path, *args)
    assert code == 2 and len(lines) == 1, lines
    assert str(path) in lines[0] and problem in lines[0], lines[0]
    assert 'published' not in stdout  # refused before any publisher existed


def test_disk_full_and_unwritable_paths(tmp_path):
    with pytest.raises(RecordingError, match=r'/dev/full: disk full'):  # every write: ENOSPC
        writer = EpisodeWriter.create('/dev/full', chunk_size=1024)
        writer.add_channel('/grounding/status', 'std_msgs/msg/String')
        for _ in range(100):
            writer.write('/grounding/status', serialize_message(String(data='x' * 200)), 1, 1)
            writer.flush()
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    for path, problem in ((tmp_path / 'no' / 'such' / 'dir' / 'x.mcap', 'does not exist'),
                          (blocker / 'x.mcap', 'not a folder'), (tmp_path, 'it is a folder')):
        with pytest.raises(RecordingError) as err:
            EpisodeWriter.create(path)
        assert str(path) in str(err.value) and problem in str(err.value)


def test_recorder_cli_reports_an_unwritable_output(tmp_path, ros_env):
    target = tmp_path / 'missing' / 'x.mcap'
    run = subprocess.run([VENV_BIN / 'icub_record', '-o', target], capture_output=True, text=True,
                         timeout=60, env=ros_env)
    assert run.returncode == 1
    assert f'{target}: its folder {target.parent} does not exist' in run.stderr + run.stdout


def test_subscription_qos_follows_the_publishers():
    reliable, best_effort = OfferedQos(True, False), OfferedQos(False, False)
    assert subscription_qos('/icub/joint_states', []) is None  # wait for a publisher
    assert subscription_qos('/icub/joint_states', [reliable]).reliable
    assert not subscription_qos('/icub/joint_states', [reliable, best_effort]).reliable
    assert subscription_qos('/grounding/command', []).reliable
    latched = subscription_qos('/grounding/status', [])
    assert latched.reliable and latched.transient_local
    assert parse_offered_qos(qos_metadata([best_effort])) == (False, False)
    assert parse_offered_qos(qos_metadata([OfferedQos(True, True)])) == (True, True)
    assert parse_offered_qos('') == (True, False)


def test_ready_waits_for_every_stream_and_every_publisher():
    """A CI run recorded the joint states and camera from 1.2 s after the ready file: the
    recorder had not discovered the bridge's writers yet, and none found counted as ready."""
    assert not_ready_for('/icub/joint_states', 0, None) == 'no publisher found yet'
    assert not_ready_for('/icub/joint_states', 1, None) == 'not subscribed yet'
    assert not_ready_for('/icub/joint_states', 2, 1) == '1 of its 2 publishers matched'
    assert not_ready_for('/icub/joint_states', 1, 1) is None
    assert not_ready_for('/grounding/command', 0, 0) is None  # nobody has to have sent a command
    assert not_ready_for('/grounding/command', 1, 0) == '0 of its 1 publishers matched'
    # A node's topic needs its writer found, events and latched ones too: a CI run's recorder,
    # ready before it had found the tracker's writer, lost the first three gaze shifts.
    for topic in ('/icub/head/command', '/icub/right_arm/command', '/grounding/words', '/grounding/status',
                  '/object_detector/features'):
        assert not_ready_for(topic, 0, 0) == 'no publisher found yet', topic
        assert not_ready_for(topic, 1, 1) is None, topic
    assert not_ready_for('/robot1/icub/camera/image_raw', 0, None, '/robot1') == 'no publisher found yet'
    assert not_ready_for('/robot1/sim/object', 0, 0, '/robot1') is None


def test_a_namespaced_graph_is_recorded_in_its_namespace():
    topics = graph_topics('/robot1/')
    assert topics['/robot1/grounding/status'] == 'std_msgs/msg/String' and '/clock' in topics
    assert not any(t.startswith('/grounding') for t in topics)
    assert subscription_qos('/robot1/grounding/status', [], '/robot1').transient_local
    assert subscription_qos('/robot1/grounding/command', [], '/robot1').reliable
    with pytest.raises(ValueError, match='absolute'):
        graph_topics('robot1')


def test_replay_timing():
    timing = ReplayTiming(rate=2.0)
    assert timing.due(3_000_000_000, 1_000_000_000) == pytest.approx(1.0)
    span = pass_length_ns(0, 1_000_000_000, 11)
    assert span == 1_100_000_000
    assert ReplayTiming(1.0, True).due(0, 0, pass_index=2, pass_length_ns=span) == pytest.approx(2.2)
    for bad in (0.0, -1.0, float('nan')):
        with pytest.raises(ValueError, match='rate'):
            ReplayTiming(bad)


def test_outcome_of_a_command():
    tracker = OutcomeTracker()
    status = lambda state, command, **kw: tracker.feed(__import__('json').dumps(
        {'state': state, 'command': command, 'stamp': 0, **kw}))
    assert status('executing', 'OLD ONE', step=3) is None  # a command from before this file
    assert status('accepted', 'USE KNIFE', grip='power') is None
    assert status('rejected', 'CHOP PEN', reason='busy: executing') is None
    assert status('rejected', 'USE KNIFE', reason='busy: executing "USE KNIFE"') is None
    outcome = status('done', 'USE KNIFE', nearest_action='CHOP', words_out='CHOP KNIFE', dtw_to_nearest=0.4)
    assert outcome.metadata() == {'command': 'USE KNIFE', 'outcome': 'done', 'nearest_action': 'CHOP',
                                  'dtw_to_nearest': '0.4', 'words_out': 'CHOP KNIFE', 'grip': 'power'}
    tracker.reset()
    assert status('rejected', 'FLY KNIFE', reason='unknown word').metadata()['outcome'] == 'rejected'
