"""Bridge + object_detector + head_tracker as real node processes, over DDS (one graph per module)."""
import math
import time

import pytest
from geometry_msgs.msg import PointStamped
from rosgraph import GraphClient, wait_for
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float32MultiArray, String

from icub_graph.launch import GraphConfig
from icub_graph.supervisor import Supervisor
from icub_ros.qos import COMMAND as RELIABLE
from icub_ros.qos import LATEST
from icub_sim.features import tool_features
from icub_sim.lexicon import load_lexicon

pytestmark = pytest.mark.graph
NODES = ('icub_bridge', 'object_detector', 'head_tracker')


class Graph:
    def __init__(self, env, log_dir):
        self.graph = Supervisor(GraphConfig(), env, log_dir, nodes=NODES, max_restarts=None, say=lambda line: None)
        self.graph.start()
        self.processes = self.graph.processes
        self.client = GraphClient('perception_test')
        self.features = self.client.collect(Float32MultiArray, '/object_detector/features', LATEST, keep=50)
        self.targets = self.client.collect(PointStamped, '/object_detector/target', keep=200)
        self.head_commands = self.client.collect(JointState, '/icub/head/command', RELIABLE)
        self.object = self.client.publisher(String, '/sim/object', RELIABLE)
        self.images = self.client.publisher(Image, '/icub/camera/image_raw', RELIABLE)
        self.target_pub = self.client.publisher(PointStamped, '/object_detector/target', RELIABLE)

    def alive(self):
        return {name: p.alive() for name, p in self.processes.items()}

    def logs(self):
        return '\n'.join(f'--- {name}\n{p.log()[-3000:]}' for name, p in self.processes.items())

    def latest_features(self):
        return None if not self.features else list(self.features[-1][1].data)

    def place(self, text):
        self.object.publish(String(data=text))

    def close(self):
        self.client.close()
        self.graph.stop()


@pytest.fixture(scope='module')
def graph_nodes(ros_context, ros_env, tmp_path_factory):
    graph = Graph(ros_env, tmp_path_factory.mktemp('perception_graph'))
    try:
        # The detector says "no tool" from its first frame: the whole chain is up.
        up = wait_for(lambda: graph.features or not all(graph.alive().values()), 90)
        assert all(graph.alive().values()), graph.logs()
        assert up, f'no features within 90 s\n{graph.logs()}'
        assert graph.client.wait_for_subscriber(graph.object)
        # The tracker's first gaze shift can be its only one (the next tools lie near it), and
        # it comes as soon as a tool is seen: on a graph up in under a second this reader was
        # not yet matched, heard no head command all module, and the tracker test failed (run 2
        # of five, 14 Dec).
        assert graph.client.wait_for_publisher('/icub/head/command', 15), graph.logs()
        yield graph
    finally:
        graph.close()


def wait_for_features(graph, expected, timeout=15.0):
    expected = [float(v) for v in expected]
    return wait_for(lambda: graph.latest_features() == expected, timeout)


@pytest.mark.parametrize('name, x, y, yaw', [
    ('KNIFE', -0.31, 0.06, 0.3), ('SLICER', -0.31, 0.05, 0.6), ('PEN', -0.30, 0.07, -0.8)])
def test_features_of_placed_tools(graph_nodes, name, x, y, yaw):
    graph_nodes.place(f'{name} {x} {y} {yaw}')
    expected = tool_features(load_lexicon().tool(name))
    assert wait_for_features(graph_nodes, expected), (
        f'{name}: latest {graph_nodes.latest_features()}\n{graph_nodes.logs()}')


def test_tracker_centres_the_tool(graph_nodes):
    commands_before = len(graph_nodes.head_commands)
    graph_nodes.place('SAW -0.27 0.12 1.2')
    # Until the detector has worked through the frames taken before the placement, its targets
    # are the previous tool's, which the tracker had centred already: counting those as the
    # saw's was this test's flake (centred at once, and no gaze shift heard yet). So only
    # targets after the detector reports the saw, and after the last gaze shift, count.
    assert wait_for_features(graph_nodes, tool_features(load_lexicon().tool('SAW'))), graph_nodes.logs()
    seen_at = time.monotonic()

    def centred():
        shifts = list(graph_nodes.head_commands)
        since = max(seen_at, shifts[-1][0] if shifts else 0.0) + 0.3
        recent = [m for t, m in list(graph_nodes.targets) if t > since]
        return len(recent) >= 3 and all(
            math.hypot(m.point.x - 160, m.point.y - 120) <= 10 for m in recent[-3:])
    assert wait_for(centred, 10.0), f'target not centred\n{graph_nodes.logs()}'
    assert len(graph_nodes.head_commands) > commands_before, 'the head did not move to the saw'
    command = graph_nodes.head_commands[-1][1]
    assert list(command.name) == ['neck_pitch', 'neck_yaw']


def test_no_tool_gives_empty_features(graph_nodes):
    graph_nodes.place('NONE')
    assert wait_for(lambda: graph_nodes.latest_features() == [], 10.0), graph_nodes.logs()


def bad_image(**fields):
    msg = Image(height=240, width=320, encoding='rgb8', step=960, data=bytes(320 * 240 * 3))
    for key, value in fields.items():
        setattr(msg, key, value)
    return msg


@pytest.mark.parametrize('fields, words', [
    (dict(encoding='mono16', step=640, data=bytes(640 * 240)), "unsupported encoding 'mono16'"),
    (dict(width=160, height=120, step=480, data=bytes(160 * 120 * 3)), 'camera model expects 320x240'),
    (dict(width=0, height=0, step=0, data=b''), 'empty image'),
])
def test_bad_images_are_logged_and_survived(graph_nodes, fields, words):
    detector = graph_nodes.processes['object_detector']
    assert graph_nodes.client.wait_for_subscriber(graph_nodes.images)
    for _ in range(3):
        graph_nodes.images.publish(bad_image(**fields))
        time.sleep(0.1)
    assert wait_for(lambda: words in detector.log(), 5.0), detector.log()[-2000:]
    assert detector.alive()
    # By arrival time, not count: the collected list keeps only its last 50 messages, so once
    # full its length no longer grows.
    since = time.monotonic()
    assert wait_for(lambda: graph_nodes.features and graph_nodes.features[-1][0] > since, 5.0), \
        'detector stopped publishing'


def test_nan_target_is_logged_and_ignored(graph_nodes):
    tracker = graph_nodes.processes['head_tracker']
    graph_nodes.client.wait_for_subscriber(graph_nodes.target_pub)
    commands = len(graph_nodes.head_commands)
    msg = PointStamped()
    msg.point.x, msg.point.y = float('nan'), 100.0
    for _ in range(3):
        graph_nodes.target_pub.publish(msg)
        time.sleep(0.1)
    assert wait_for(lambda: 'not finite' in tracker.log(), 5.0), tracker.log()[-2000:]
    assert tracker.alive() and len(graph_nodes.head_commands) == commands
    graph_nodes.place('BLADE -0.31 0.06 0.2')
    assert wait_for_features(graph_nodes, tool_features(load_lexicon().tool('BLADE')))
