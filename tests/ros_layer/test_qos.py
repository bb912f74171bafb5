"""The QoS profiles of icub_ros/qos.py, each policy as docs/architecture.md's topic table and the
nodes intend it, and the graph's topics: the profile each node uses on them, and that each
reader is matched by its writer (a reliable or transient-local reader needs a writer that is)."""
import ast
import importlib.util
from pathlib import Path

import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from icub_ros import qos

R, BE = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
V, TL = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL
LAST, ALL = HistoryPolicy.KEEP_LAST, HistoryPolicy.KEEP_ALL

# name: (reliability, durability, history, depth; None where keep-all makes depth moot)
EXPECTED = {
    'SENSOR_PUBLISHER': (R, V, LAST, 10),        # a driver's streams: reliable, so both kinds of reader connect
    'JOINT_STATE_PUBLISHER': (R, V, LAST, 100),  # a second of 100 Hz states for a stalled reliable reader
    'SENSOR_SUBSCRIBER': (BE, V, LAST, 5),       # the sensor-data profile: a slow reader never holds a driver
    'COMMAND': (R, V, LAST, 10),                 # every command matters, none replayed to a late joiner
    'LATEST': (R, TL, LAST, 1),                  # the latest value, also for a late joiner
    'STATUS': (R, TL, LAST, 10),                 # the recent history, replayed to a late joiner
    'COMMAND_QUEUE': (R, V, ALL, None),          # the network keeps every command: answered or counted
    'STATUS_READER': (R, TL, LAST, 20000),       # a client's reader: a flood of answers is not lost
    'JOINT_STATE_COUNTER': (R, V, LAST, 500),    # a benchmark counts every 100 Hz state
}
PROFILES = {name: value for name, value in vars(qos).items() if isinstance(value, QoSProfile) and name.isupper()}


def test_every_profile_has_its_expectation_here():
    assert set(PROFILES) <= set(EXPECTED), f'say what {sorted(set(PROFILES) - set(EXPECTED))} must be'


@pytest.mark.parametrize('name', sorted(EXPECTED))
def test_each_profile_has_its_policies(name):
    if name not in PROFILES and name in ('COMMAND_QUEUE', 'STATUS_READER', 'JOINT_STATE_COUNTER'):
        pytest.skip(f'{name} is not in icub_ros.qos in this tree')
    profile = PROFILES[name]
    reliability, durability, history, depth = EXPECTED[name]
    assert profile.reliability == reliability
    assert profile.durability == durability
    assert profile.history == history
    if depth is not None:
        assert profile.depth == depth


def compatible(writer: QoSProfile, reader: QoSProfile) -> bool:
    """DDS request-offered matching on the two policies the graph sets."""
    reliable_ok = reader.reliability != R or writer.reliability == R
    durable_ok = reader.durability != TL or writer.durability == TL
    return reliable_ok and durable_ok


def test_the_matching_rule_itself():
    assert compatible(qos.SENSOR_PUBLISHER, qos.SENSOR_SUBSCRIBER)
    assert not compatible(qos.SENSOR_SUBSCRIBER, qos.COMMAND)   # a best-effort writer, a reliable reader
    assert not compatible(qos.COMMAND, qos.STATUS)              # a volatile writer, a transient-local reader


# The graph's four nodes: topic -> the profile its writer uses, and its readers' (docs/architecture.md).
TOPICS = {
    'icub/joint_states': ('JOINT_STATE_PUBLISHER', {'SENSOR_SUBSCRIBER'}),
    'icub/camera/image_raw': ('SENSOR_PUBLISHER', {'SENSOR_SUBSCRIBER'}),
    'icub/camera/camera_info': ('SENSOR_PUBLISHER', {'SENSOR_SUBSCRIBER'}),
    'icub/right_arm/command': ('COMMAND', {'COMMAND'}),
    'icub/head/command': ('COMMAND', {'COMMAND'}),
    'icub/right_hand/grasp': ('COMMAND', {'COMMAND'}),
    'sim/object': (None, {'COMMAND'}),                          # written by users, tests, the viewer
    'grounding/command': (None, {'COMMAND_QUEUE'}),
    'grounding/words': ('COMMAND', set()),
    'grounding/status': ('STATUS', set()),
    'object_detector/features': ('LATEST', {'LATEST'}),
    'object_detector/status': ('LATEST', set()),
    'object_detector/target': ('SENSOR_PUBLISHER', {'SENSOR_SUBSCRIBER'}),
    'object_detector/segmented': ('SENSOR_PUBLISHER', set()),
    '/clock': ('SENSOR_PUBLISHER', set()),
}
NODES = ['icub_bridge', 'object_detector', 'head_tracker', 'grounding_net']


def endpoints():
    """(node, 'pub'|'sub', topic, profile name) for every literal topic with a qos.NAME profile."""
    found = []
    for node in NODES:
        source = Path(importlib.util.find_spec(f'{node}.node').origin)   # found, not imported
        for call in ast.walk(ast.parse(source.read_text())):
            if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Attribute)
                    and call.func.attr in ('create_publisher', 'create_subscription')):
                continue
            args = call.args
            topic = args[1] if len(args) > 1 else None
            profile = args[-1] if len(args) >= 3 else None
            if (isinstance(topic, ast.Constant) and isinstance(profile, ast.Attribute)
                    and isinstance(profile.value, ast.Name) and profile.value.id == 'qos'):
                kind = 'pub' if call.func.attr == 'create_publisher' else 'sub'
                found.append((node, kind, topic.value, profile.attr))
    return found


def test_the_nodes_use_the_profiles_the_topic_table_names():
    found = endpoints()
    assert len(found) >= 20, found   # the scan still finds the nodes' endpoints
    for node, kind, topic, profile in found:
        assert topic in TOPICS, f'{node} uses {topic}, which the table here does not list'
        writer, readers = TOPICS[topic]
        if kind == 'pub':
            assert profile == writer, f'{node} writes {topic} with qos.{profile}, not qos.{writer}'
        else:
            assert profile in readers, f'{node} reads {topic} with qos.{profile}, not one of {readers}'


@pytest.mark.parametrize('topic', sorted(TOPICS))
def test_each_reader_of_the_graph_is_matched_by_its_writer(topic):
    writer, readers = TOPICS[topic]
    writer = PROFILES.get(writer) if writer else qos.COMMAND      # users' writers: icub_ros.clients
    for reader in readers:
        if reader not in PROFILES:
            pytest.skip(f'{reader} is not in icub_ros.qos in this tree')
        assert compatible(writer, PROFILES[reader]), f'{topic}: a {reader} reader does not match its writer'
