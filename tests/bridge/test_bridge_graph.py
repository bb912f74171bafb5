"""icub_bridge as a real node process, talked to over DDS (one bridge for the module)."""
import math
import time

import numpy as np
import pytest
from rosgraph import GraphClient, NodeProcess, wait_for
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import String

from icub_bridge.simulation import home_arm_positions
from icub_ros.images import image_to_rgb
from icub_ros.qos import COMMAND as RELIABLE
from icub_sim.camera import CameraIntrinsics
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS

pytestmark = pytest.mark.graph
ARM_POSE = dict(zip(ARM_JOINTS, (-0.7, 0.5, 0.3, 1.3, 0.2, -0.3, 0.1)))
HOME = dict(zip(ARM_JOINTS, home_arm_positions()[0]))


class Bridge:
    """The bridge process and the test's subscriptions and publishers on its topics."""

    def __init__(self, env, log_dir):
        self.process = NodeProcess('icub_bridge', env, log_dir=log_dir)
        self.client = GraphClient('bridge_test')
        self.joints = self.client.collect(JointState, '/icub/joint_states', keep=2000)
        self.images = self.client.collect(Image, '/icub/camera/image_raw', keep=100)
        self.infos = self.client.collect(CameraInfo, '/icub/camera/camera_info', keep=10)
        self.arm = self.client.publisher(JointState, '/icub/right_arm/command', RELIABLE)
        self.head = self.client.publisher(JointState, '/icub/head/command', RELIABLE)
        self.object = self.client.publisher(String, '/sim/object', RELIABLE)
        self.grasp = self.client.publisher(String, '/icub/right_hand/grasp', RELIABLE)

    def wait_up(self, timeout=60.0):
        up = wait_for(lambda: len(self.images) > 2 or not self.process.alive(), timeout)
        assert self.process.alive(), f'bridge exited:\n{self.process.log()}'
        assert up, f'no camera frames in {timeout} s:\n{self.process.log()}'
        for pub in (self.arm, self.head, self.object, self.grasp):
            assert self.client.wait_for_subscriber(pub), 'bridge does not subscribe to commands'

    def positions(self, names):
        _, msg = self.joints[-1]
        by_name = dict(zip(msg.name, msg.position))
        return np.array([by_name[n] for n in names])

    def send_joints(self, publisher, targets: dict):
        publisher.publish(JointState(name=list(targets), position=[float(v) for v in targets.values()]))

    def frame_after(self, t, timeout=5.0):
        """The first camera frame rendered from a snapshot taken after monotonic time t."""
        # A frame's stamp is the moment its snapshot was taken; a received frame younger than
        # two camera periods after t is certain to show the world after t.
        found = wait_for(lambda: [m for r, m in list(self.images) if r > t + 0.2], timeout)
        assert found, 'no camera frame arrived'
        return image_to_rgb(found[0])

    def settled_frame(self, seconds=1.0):
        time.sleep(seconds)
        return self.frame_after(time.monotonic())

    def log_mark(self):
        return len(self.process.log())

    def wait_log(self, mark, text, timeout=5.0):
        return wait_for(lambda: text in self.process.log()[mark:], timeout)

    def assert_alive_and_publishing(self):
        t = time.monotonic()
        assert self.process.alive(), self.process.log()[-3000:]
        assert wait_for(lambda: self.joints[-1][0] > t and self.images[-1][0] > t, 3.0), \
            'bridge stopped publishing'

    def close(self):
        self.client.close()
        return self.process.stop()


@pytest.fixture(scope='module')
def bridge(ros_context, ros_env, tmp_path_factory):
    b = Bridge(ros_env, tmp_path_factory.mktemp('bridge'))
    try:
        b.wait_up()
        yield b
    finally:
        code = b.close()
        print(f'bridge exit code {code}')


def changed_fraction(a, b, threshold=30):
    return float((np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > threshold).mean())


def test_the_bridge_starts_with_the_hand_at_home(bridge):
    # The first test on this bridge: nothing has moved the arm yet.
    np.testing.assert_allclose(bridge.positions(ARM_JOINTS), list(HOME.values()), atol=0.01)
    assert 'start pose: the hand at home' in bridge.process.log()


def test_rates(bridge):
    time.sleep(0.5)
    t0 = time.monotonic()
    time.sleep(3.0)
    t1 = time.monotonic()
    joint_rate = sum(t0 <= r < t1 for r, _ in list(bridge.joints)) / (t1 - t0)
    image_rate = sum(t0 <= r < t1 for r, _ in list(bridge.images)) / (t1 - t0)
    print(f'{{"joint_states_hz": {joint_rate:.1f}, "image_hz": {image_rate:.1f}}}')
    assert joint_rate >= 50
    assert image_rate >= 10


def test_joint_states_are_stamped_and_named(bridge):
    messages = [m for _, m in list(bridge.joints)[-20:]]
    for name in ARM_JOINTS + NECK_JOINTS:
        assert name in messages[-1].name
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in messages]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert abs(stamps[-1] - time.time()) < 5.0
    assert len(messages[-1].position) == len(messages[-1].name) == len(messages[-1].velocity)


def test_camera_image_and_info(bridge):
    _, image = bridge.images[-1]
    assert (image.width, image.height, image.encoding) == (320, 240, 'rgb8')
    assert bridge.infos, 'no camera_info'
    _, info = bridge.infos[-1]
    k = CameraIntrinsics()
    np.testing.assert_allclose(np.reshape(info.k, (3, 3)), k.matrix())
    assert (info.width, info.height) == (k.width, k.height)
    assert info.header.frame_id == image.header.frame_id


def test_a_commanded_arm_pose_is_reached_within_2_s(bridge):
    bridge.send_joints(bridge.arm, ARM_POSE)
    sent = time.monotonic()
    target = np.array(list(ARM_POSE.values()))
    reached = wait_for(lambda: np.abs(bridge.positions(ARM_JOINTS) - target).max() < 0.01, 2.0, 0.01)
    error = np.abs(bridge.positions(ARM_JOINTS) - target).max()
    assert reached, f'arm {error:.4f} rad from the commanded pose {time.monotonic() - sent:.2f} s after'
    bridge.send_joints(bridge.arm, HOME)


def test_a_subset_of_arm_joints_moves_only_those(bridge):
    bridge.send_joints(bridge.arm, HOME)
    time.sleep(1.5)
    before = bridge.positions(ARM_JOINTS)
    bridge.send_joints(bridge.arm, {'r_elbow': 1.4})
    time.sleep(1.5)
    after = bridge.positions(ARM_JOINTS)
    k = ARM_JOINTS.index('r_elbow')
    assert abs(after[k] - 1.4) < 0.01
    np.testing.assert_allclose(np.delete(after, k), np.delete(before, k), atol=0.01)
    bridge.send_joints(bridge.arm, HOME)


def test_a_commanded_neck_pose_moves_the_camera_view(bridge):
    bridge.send_joints(bridge.head, {'neck_pitch': 0.0, 'neck_roll': 0.0, 'neck_yaw': 0.0})
    before = bridge.settled_frame()
    bridge.send_joints(bridge.head, {'neck_yaw': 0.35, 'neck_pitch': 0.2})
    assert wait_for(lambda: abs(bridge.positions(['neck_yaw'])[0] - 0.35) < 0.01, 2.0)
    moved = bridge.settled_frame(0.2)
    bridge.send_joints(bridge.head, {'neck_pitch': 0.0, 'neck_roll': 0.0, 'neck_yaw': 0.0})
    back = bridge.settled_frame(1.5)
    assert changed_fraction(before, moved) > 0.05
    assert changed_fraction(before, back) < 0.01


def test_a_placed_tool_appears_where_the_empty_table_was(bridge):
    bridge.send_joints(bridge.head, {'neck_pitch': 0.0, 'neck_roll': 0.0, 'neck_yaw': 0.0})
    bridge.object.publish(String(data='NONE'))
    empty = bridge.settled_frame()
    bridge.object.publish(String(data='KNIFE -0.31 0.06 0.0'))
    with_knife = bridge.settled_frame()
    changed = np.abs(with_knife.astype(int) - empty.astype(int)).sum(axis=2) > 30
    assert changed.sum() > 100, 'the knife did not show up'
    rows, cols = np.nonzero(changed)
    # Red where the table was: the knife's colour, in one compact blob.
    mean_colour = with_knife[changed].mean(axis=0)
    assert mean_colour[0] > 150 and mean_colour[1] < 80 and mean_colour[2] < 80
    assert cols.max() - cols.min() < 160 and rows.max() - rows.min() < 160
    bridge.object.publish(String(data='NONE'))
    cleared = bridge.settled_frame()
    assert changed_fraction(empty, cleared) < 0.002


def test_a_grasped_tool_leaves_the_table_and_comes_back_on_release(bridge):
    bridge.send_joints(bridge.head, {'neck_pitch': 0.0, 'neck_roll': 0.0, 'neck_yaw': 0.0})
    bridge.send_joints(bridge.arm, HOME)
    bridge.object.publish(String(data='SAW -0.31 0.04 0.0'))
    on_table = bridge.settled_frame(1.5)
    mark = bridge.log_mark()
    bridge.grasp.publish(String(data='power'))
    assert bridge.wait_log(mark, 'SAW in a power grip'), bridge.process.log()[-2000:]
    in_hand = bridge.settled_frame()
    green = lambda img: (img[..., 1] > 150) & (img[..., 0] < 100) & (img[..., 2] < 100)
    # The saw's pixels moved: most of where it lay is table again.
    assert (green(on_table) & ~green(in_hand)).sum() > 0.5 * green(on_table).sum()
    mark = bridge.log_mark()
    bridge.grasp.publish(String(data='release'))
    assert bridge.wait_log(mark, 'released')
    back = bridge.settled_frame()
    assert changed_fraction(on_table, back) < 0.01
    bridge.object.publish(String(data='NONE'))


@pytest.mark.parametrize('text, expected', [('pinch', 'unknown grip'), ('power', 'no tool on the table')])
def test_a_bad_grasp_is_rejected_and_changes_nothing(bridge, text, expected):
    bridge.object.publish(String(data='NONE'))
    time.sleep(0.3)
    mark = bridge.log_mark()
    bridge.grasp.publish(String(data=text))
    assert bridge.wait_log(mark, expected), bridge.process.log()[-2000:]
    bridge.assert_alive_and_publishing()


BAD_JOINT_COMMANDS = [
    ('unknown joint', 'arm', JointState(name=['r_elbow', 'l_elbow'], position=[1.0, 1.0]),
     "unknown joint(s) 'l_elbow'"),
    ('NaN', 'arm', JointState(name=['r_elbow'], position=[math.nan]), 'non-finite'),
    ('inf', 'head', JointState(name=['neck_yaw'], position=[math.inf]), 'non-finite'),
    ('length mismatch', 'arm', JointState(name=['r_elbow', 'r_wrist_yaw'], position=[1.0]),
     '2 joint names but 1 positions'),
    ('empty', 'head', JointState(), 'empty command'),
    ('arm joint on the head topic', 'head', JointState(name=['r_elbow'], position=[1.0]), 'unknown joint'),
]


@pytest.mark.parametrize('case, topic, msg, expected', BAD_JOINT_COMMANDS,
                         ids=[c[0] for c in BAD_JOINT_COMMANDS])
def test_bad_joint_commands_are_logged_and_change_nothing(bridge, case, topic, msg, expected):
    names = ARM_JOINTS + NECK_JOINTS
    before = bridge.positions(names)
    mark = bridge.log_mark()
    (bridge.arm if topic == 'arm' else bridge.head).publish(msg)
    assert bridge.wait_log(mark, expected), f'no log line with {expected!r}:\n{bridge.process.log()[mark:]}'
    time.sleep(0.5)
    bridge.assert_alive_and_publishing()
    np.testing.assert_allclose(bridge.positions(names), before, atol=0.01)


@pytest.mark.parametrize('text, expected', [
    ('SPOON', "unknown tool 'SPOON'"), ('KNIFE 0.1', 'TOOL x y'), ('KNIFE x y 0', 'numbers'),
    ('KNIFE 5 5 0', 'off the table'), ('', 'empty')])
def test_bad_object_commands_are_logged_and_change_nothing(bridge, text, expected):
    bridge.object.publish(String(data='SAW'))
    with_saw = bridge.settled_frame()
    mark = bridge.log_mark()
    bridge.object.publish(String(data=text))
    assert bridge.wait_log(mark, expected), f'no log line with {expected!r}:\n{bridge.process.log()[mark:]}'
    bridge.assert_alive_and_publishing()
    assert changed_fraction(with_saw, bridge.settled_frame(0.3)) < 0.002  # the saw is still there
    bridge.object.publish(String(data='NONE'))


def test_out_of_limit_positions_are_clamped_with_a_warning(bridge):
    mark = bridge.log_mark()
    bridge.send_joints(bridge.head, {'neck_yaw': 3.0})
    assert bridge.wait_log(mark, 'clamped'), bridge.process.log()[mark:]
    upper = 0.8726646259971648
    assert wait_for(lambda: abs(bridge.positions(['neck_yaw'])[0] - upper) < 0.01, 2.0)
    bridge.assert_alive_and_publishing()
    bridge.send_joints(bridge.head, {'neck_yaw': 0.0})


def test_sigint_stops_the_bridge_and_its_render_worker(ros_context, ros_env, tmp_path):
    import os
    process = NodeProcess('icub_bridge', ros_env, log_dir=tmp_path)
    try:
        assert wait_for(lambda: 'simulating' in process.log(), 30.0), process.log()
        children = _children(process.pid)
        assert children, 'no render worker process'
    finally:
        code = process.stop()
    assert code == 0, process.log()
    for pid in children:
        assert wait_for(lambda: not os.path.exists(f'/proc/{pid}'), 5.0), f'worker {pid} left running'


def _children(pid):
    import pathlib
    found = []
    for status in pathlib.Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = status.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(status.parent.name))
    return found


@pytest.mark.parametrize('parameter, expected', [
    ('camera_rate:=0.0', 'camera_rate'),
    ('start_arm:=[0.1, 0.2]', 'start_arm needs 7 values'),
    ('lexicon_path:=/no/such/lexicon.json', 'lexicon file not found')])
def test_a_bad_parameter_stops_the_bridge_with_the_reason(ros_env, tmp_path, parameter, expected):
    process = NodeProcess('icub_bridge', ros_env, args=['--ros-args', '-p', parameter], log_dir=tmp_path)
    try:
        assert wait_for(lambda: not process.alive(), 30.0), 'bridge kept running'
    finally:
        code = process.stop()
    assert code == 2
    assert expected in process.log_path.read_text()
