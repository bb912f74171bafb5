"""The live graph under bad input and floods: malformed messages on every topic every
node subscribes to, a flood of commands, commands right after placements, and a monitor that
checks every joint state against the URDF limits throughout. One graph for the module."""
from __future__ import annotations

import contextlib
import json
import os
import struct
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped
from livegraph import LiveGraph, default_checkpoint
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph import ROOT, realtime_permitted, wait_for
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float32MultiArray, String

from grounding_lab.data import load_dataset
from grounding_net.runner import echo
from icub_ros.qos import COMMAND, LATEST
from icub_ros.realtime import wanted_priority
from icub_sim.robot import ARM_JOINTS, DEFAULT_MODEL, NECK_JOINTS, resolved_urdf

pytestmark = pytest.mark.graph
DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
FEATURES = DATASET['features']
REPORT = ROOT / 'out' / 'reliability' / 'malformed.json'
LIMIT_TOLERANCE = 1e-3  # rad: PyBullet's joint limits hold to this


def urdf_limits(model: str = DEFAULT_MODEL) -> dict[str, tuple[float, float]]:
    limits = {}
    for joint in ET.parse(resolved_urdf(model)).getroot().iter('joint'):
        limit = joint.find('limit')
        if joint.get('type') in ('revolute', 'prismatic') and limit is not None:
            limits[joint.get('name')] = (float(limit.get('lower')), float(limit.get('upper')))
    return limits


class LimitMonitor:
    """Checks every joint state the bridge publishes (its own subscription, full rate)."""

    def __init__(self, client, bridge_pid: int):
        self.limits = urdf_limits()
        self.checked = 0
        self.values = 0
        self.violations: list[str] = []
        self.worst = 0.0
        client.node.create_subscription(JointState, '/icub/joint_states', self.check, qos_profile_sensor_data)

    def check(self, msg: JointState) -> None:
        if msg.header.frame_id == 'malformed-test':  # this test's own bad messages
            return
        self.checked += 1
        for name, position in zip(msg.name, msg.position):
            if name not in self.limits:
                continue
            self.values += 1
            lower, upper = self.limits[name]
            beyond = max(lower - position, position - upper, 0.0)
            self.worst = max(self.worst, beyond)
            if beyond > LIMIT_TOLERANCE and len(self.violations) < 20:
                self.violations.append(f'{name}={position:.4f} outside [{lower:.4f}, {upper:.4f}]')


@pytest.fixture(scope='module')
def live(ros_env, ros_context, tmp_path_factory):
    graph = LiveGraph(ros_env, default_checkpoint(), tmp_path_factory.mktemp('faults-logs'))
    # Statuses from a deep queue: a flood of answers must not be lost in the test's own reader.
    graph.deep_statuses = graph.client.collect(String, '/grounding/status', QoSProfile(
        depth=20000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
        keep=20000)
    graph.monitor = LimitMonitor(graph.client, 0)
    try:
        graph.wait_until_up()
        # and the camera is through to the detector (its render workers start last)
        assert wait_for(lambda: graph.features, 90), graph.logs()
        yield graph
    finally:
        graph.close()


def node_process(live, name):
    return next(p for p in live.processes if p.name == name)


def rss_mb(pid: int) -> float:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1]) / 1024
    raise RuntimeError('no VmRSS')


def statuses_after(live, index: int) -> list[dict]:
    return [json.loads(m.data) for _, m in list(live.deep_statuses)[index:]]


# --- latching: a command said at once after a placement uses the new tool ---------------------
def test_a_command_right_after_a_placement_never_uses_the_previous_tool(live):
    trained = {(s['action_word'], s['object_word']): s['action'] for s in DATASET['sequences'] if s['stage'] in (2, 3)}
    tools = [o for (_, o) in trained]
    commands = [(a, o, act) for (a, o), act in trained.items()]
    live.place('NONE', None)
    results, previous, misread = [], None, 0
    rng = np.random.default_rng(12)
    for i in range(12):
        # a different tool each time, so the previous tool's code would show
        choices = [c for c in commands if c[1] != previous]
        action_word, tool, action = choices[rng.integers(len(choices))]
        x, y, yaw = rng.uniform(-0.31, -0.27), rng.uniform(0.05, 0.12), rng.uniform(-0.8, 1.2)
        live.place_pub.publish(String(data=f'{tool} {x:.3f} {y:.3f} {yaw:.2f}'))
        text = f'{action_word} [latch {i}] {tool}'
        statuses = live.say(text, timeout=40)              # said at once, no wait for the detector
        final = statuses[-1]
        results.append((tool, final['state'], final.get('nearest_action'), action))
        accepted = [s for s in statuses if s['state'] == 'accepted']
        if accepted:   # the property: the code it latched is never the previous tool's
            latched = accepted[0]['features']
            assert previous is None or latched != [int(v) for v in np.round(FEATURES[previous])], (
                text, 'latched the previous tool', previous, latched)
            misread += latched != [int(v) for v in np.round(FEATURES[tool])]   # the detector's error
        if final['state'] == 'done' and latched == [int(v) for v in np.round(FEATURES[tool])]:
            assert final['nearest_action'] == action, (text, final)
        elif final['state'] == 'rejected':
            assert 'tool not yet recognised' in final['reason'], final
        else:          # aborted: the robot was not heard (a loaded machine); honest, not a latch
            assert final['state'] == 'aborted' and accepted, statuses
        previous = tool
    assert len(set(tools)) > 1
    done = sum(r[1] == 'done' for r in results)
    print(json.dumps({'latch_commands': len(results), 'done': done, 'detector_misread': misread,
                      'rejected': sum(r[1] == 'rejected' for r in results),
                      'aborted': sum(r[1] == 'aborted' for r in results)}))
    assert done >= 6, results  # rejections and aborts are honest, but most should execute


# --- a flood of commands ------------------------------------------------------------------
@contextlib.contextmanager
def at_the_networks_priority():
    """This thread at the network's real-time priority while it floods, where it has one: a
    real-time network takes each command as it comes, ahead of an ordinary flooder, which then
    cannot send the flood the test is about (844 a second in a CI run, 1,000 wanted)."""
    priority = wanted_priority()
    raised = bool(priority) and realtime_permitted()
    if raised:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # this thread only
    try:
        yield
    finally:
        if raised:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def test_a_flood_of_commands_is_answered_or_counted_and_the_node_recovers(live):
    net = node_process(live, 'grounding_net')
    live.place('KNIFE', FEATURES['KNIFE'])
    rss_before = rss_mb(net.pid)
    flood_pub = live.client.publisher(String, '/grounding/command', QoSProfile(
        depth=10000, reliability=ReliabilityPolicy.RELIABLE))
    assert live.client.wait_for_subscriber(flood_pub, 10)
    first = len(live.deep_statuses)
    sent, texts = 0, set()
    with at_the_networks_priority():
        started = time.monotonic()
        while time.monotonic() - started < 5.0:            # >= 1,000 commands a second for 5 s
            for _ in range(20):
                text = (f'USE [flood {sent}] KNIFE' if sent % 3 == 0 else
                        f'FLY{sent} ' + 'X' * (500 if sent % 3 == 1 else 10))
                flood_pub.publish(String(data=text))
                texts.add(echo(text))
                sent += 1
            time.sleep(max(0.0, started + sent / 1100 - time.monotonic()))
        rate = sent / (time.monotonic() - started)
    assert rate >= 1000, rate

    def settled():
        flood = statuses_after(live, first)
        answered = {s['command'] for s in flood if s['command'] in texts and s['state'] in ('accepted', 'rejected')}
        dropped = sum(s.get('dropped', 0) for s in flood if s['state'] == 'dropped')
        return (answered, dropped, flood) if len(answered) + dropped >= sent else None
    assert wait_for(settled, 30), 'answers and the dropped count never added up'
    time.sleep(1.5)                                        # any late answer or count
    answered, dropped, flood = settled()
    first_answers = [s for s in flood if s['command'] in texts and s['state'] in ('accepted', 'rejected')]
    assert len(first_answers) == len(answered), 'a command was answered twice'
    assert len(answered) + dropped == sent, (len(answered), dropped, sent)
    assert all(len(s['command']) <= 80 + 30 for s in first_answers), 'an echo is unbounded'
    # Every flood command is answered or counted by now, so no more can be accepted: wait
    # until each one that was accepted has finished, then a valid command executes correctly.
    accepted = {s['command'] for s in first_answers if s['state'] == 'accepted'}
    finished = lambda: {s['command'] for s in statuses_after(live, first) if s['state'] in ('done', 'aborted')}
    assert wait_for(lambda: accepted <= finished(), 60), ('an accepted flood command never finished', accepted)
    live.place('KNIFE', FEATURES['KNIFE'])
    final = live.say('CHOP KNIFE')[-1]
    assert final['state'] == 'done' and final['nearest_action'] == 'CHOP', final
    growth = rss_mb(net.pid) - rss_before
    print(json.dumps({'flood_sent': sent, 'rate_per_s': round(rate), 'answered': len(answered),
                      'dropped': dropped, 'rss_growth_mb': round(growth, 2)}))
    assert growth < 10.0, growth
    assert net.alive()


# --- malformed messages on every subscribed topic -----------------------------------------
def js(names, positions, stamped=True):
    msg = JointState(name=list(names), position=[float(p) for p in positions])
    msg.header.frame_id = 'malformed-test'
    return msg


def image(width=320, height=240, encoding='rgb8', step=None, data=None):
    channels = 1 if encoding in ('mono8', 'mono16') else 3
    step = width * channels * (2 if encoding == 'mono16' else 1) if step is None else step
    data = bytes(step * height) if data is None else data
    return Image(width=width, height=height, encoding=encoding, step=step, data=data)


def camera_info(width=320, height=240, k=(277.0, 0, 160.0, 0, 277.0, 120.0, 0, 0, 1)):
    return CameraInfo(width=width, height=height, k=[float(v) for v in k])


def target(x, y):
    msg = PointStamped()
    msg.point.x, msg.point.y, msg.point.z = x, y, 100.0
    return msg


def raw_string(payload: bytes) -> bytes:
    """A std_msgs/String in CDR whose bytes are not UTF-8-clean (rclpy cannot build one)."""
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(payload) + 1) + payload + b'\x00'


NAN, INF = float('nan'), float('inf')
ARM = list(ARM_JOINTS)
ALL = ARM + list(NECK_JOINTS)
HUGE = 20_000
# (topic, type, qos, kind, message, {node: words its log must show})
CASES = [
    ('/icub/right_arm/command', JointState, COMMAND, 'empty', js([], []), {'icub_bridge': 'empty'}),
    ('/icub/right_arm/command', JointState, COMMAND, 'sizes differ', js(ARM, [0.1] * 3),
     {'icub_bridge': 'names but 3 positions'}),
    ('/icub/right_arm/command', JointState, COMMAND, 'unknown names', js(['elbow_x'], [0.1]),
     {'icub_bridge': 'unknown joint'}),
    ('/icub/right_arm/command', JointState, COMMAND, 'NaN', js(ARM, [NAN] * 7), {'icub_bridge': 'non-finite'}),
    ('/icub/right_arm/command', JointState, COMMAND, 'inf', js(ARM, [INF] * 7), {'icub_bridge': 'non-finite'}),
    ('/icub/right_arm/command', JointState, COMMAND, 'huge', js([f'j{i}' for i in range(HUGE)], [0.0] * HUGE),
     {'icub_bridge': 'unknown joint'}),
    ('/icub/head/command', JointState, COMMAND, 'empty', js([], []), {'icub_bridge': 'empty'}),
    ('/icub/head/command', JointState, COMMAND, 'sizes differ', js(['neck_pitch'], [0.1, 0.2]),
     {'icub_bridge': 'names but 2 positions'}),
    ('/icub/head/command', JointState, COMMAND, 'arm joints', js(['r_elbow'], [0.1]), {'icub_bridge': 'r_elbow'}),
    ('/icub/head/command', JointState, COMMAND, 'NaN', js(['neck_pitch'], [NAN]), {'icub_bridge': 'non-finite'}),
    ('/sim/object', String, COMMAND, 'empty', String(data=''), {'icub_bridge': 'empty'}),
    ('/sim/object', String, COMMAND, 'unknown tool', String(data='BANANA'), {'icub_bridge': 'unknown tool'}),
    ('/sim/object', String, COMMAND, 'NaN position', String(data='KNIFE nan 0.1'), {'icub_bridge': 'finite'}),
    ('/sim/object', String, COMMAND, 'not UTF-8', raw_string(b'\xff\xfeKNIFE\xc3('), {'icub_bridge': 'unknown tool'}),
    ('/sim/object', String, COMMAND, 'huge', String(data='KNIFE ' * 20_000), {'icub_bridge': 'characters)'}),
    ('/icub/right_hand/grasp', String, COMMAND, 'unknown grip', String(data='squeeze'),
     {'icub_bridge': '/grasp'}),
    ('/icub/right_hand/grasp', String, COMMAND, 'not UTF-8', raw_string(b'\xff\xc3('), {'icub_bridge': '/grasp'}),
    ('/icub/camera/image_raw', Image, COMMAND, 'wrong encoding', image(encoding='mono16'),
     {'object_detector': "unsupported encoding 'mono16'"}),
    ('/icub/camera/image_raw', Image, COMMAND, 'wrong dimensions', image(160, 120),
     {'object_detector': 'camera model expects 320x240'}),
    ('/icub/camera/image_raw', Image, COMMAND, 'empty', image(0, 0, step=0, data=b''),
     {'object_detector': 'empty image'}),
    ('/icub/camera/image_raw', Image, COMMAND, 'short step', image(step=100), {'object_detector': 'step 100'}),
    ('/icub/camera/image_raw', Image, COMMAND, 'short data', image(data=bytes(1000)),
     {'object_detector': 'bytes of data'}),
    ('/icub/camera/image_raw', Image, COMMAND, 'huge', image(2000, 2000),
     {'object_detector': 'camera model expects 320x240'}),
    ('/icub/camera/camera_info', CameraInfo, COMMAND, 'no size', camera_info(0, 0),
     {'object_detector': 'has no size', 'head_tracker': 'has no size'}),
    ('/icub/camera/camera_info', CameraInfo, COMMAND, 'NaN K', camera_info(k=(NAN,) * 9),
     {'object_detector': 'not a pinhole', 'head_tracker': 'not a pinhole'}),
    ('/icub/camera/camera_info', CameraInfo, COMMAND, 'zero focal length', camera_info(k=(0,) * 9),
     {'object_detector': 'not a pinhole', 'head_tracker': 'not a pinhole'}),
    ('/icub/joint_states', JointState, COMMAND, 'sizes differ', js(ALL, [0.0] * 3),
     {'object_detector': 'names but 3 positions', 'head_tracker': 'names but 3 positions',
      'grounding_net': 'names but 3 positions'}),
    ('/icub/joint_states', JointState, COMMAND, 'NaN', js(ALL, [NAN] * len(ALL)),
     {'object_detector': 'non-finite', 'head_tracker': 'non-finite', 'grounding_net': 'non-finite'}),
    ('/icub/joint_states', JointState, COMMAND, 'inf', js(ALL, [INF] * len(ALL)),
     {'object_detector': 'non-finite', 'head_tracker': 'non-finite', 'grounding_net': 'non-finite'}),
    ('/icub/joint_states', JointState, COMMAND, 'wrong names', js(['a', 'b'], [0.0, 0.0]),
     {'object_detector': 'none of the joints neck_pitch', 'head_tracker': 'none of the joints neck_pitch',
      'grounding_net': 'no r_shoulder'}),
    ('/icub/joint_states', JointState, COMMAND, 'empty', js([], []),
     {'object_detector': 'none of the joints neck_pitch', 'head_tracker': 'none of the joints neck_pitch',
      'grounding_net': 'no r_shoulder'}),
    ('/object_detector/target', PointStamped, COMMAND, 'NaN', target(NAN, 100.0), {'head_tracker': 'not finite'}),
    ('/object_detector/target', PointStamped, COMMAND, 'inf', target(INF, -INF), {'head_tracker': 'not finite'}),
    ('/object_detector/features', Float32MultiArray, LATEST, 'wrong size', Float32MultiArray(data=[1.0] * 15),
     {'grounding_net': 'features of 15 values'}),
    ('/object_detector/features', Float32MultiArray, LATEST, 'NaN', Float32MultiArray(data=[NAN] * 16),
     {'grounding_net': 'features of 16 values'}),
    ('/object_detector/features', Float32MultiArray, LATEST, 'huge', Float32MultiArray(data=[1.0] * HUGE),
     {'grounding_net': 'values (expected 16)'}),
]
COMMAND_CASES = [  # grounding/command: the answer is a `rejected` status naming the problem
    ('empty', String(data=''), 'empty command'),
    ('unknown words', String(data='FLY KITE'), 'unknown words'),
    ('huge', String(data='W ' * 500_000), 'unknown word'),
    ('not UTF-8', raw_string(b'\xff\xfe \xc3( KNIFE'), 'unknown word'),
]
REPEATS = 5  # each kind is sent this many times: the warning is throttled to one


def _expectations() -> dict:
    """{(node, topic, words): how many cases expect that warning}."""
    counts: dict = {}
    for topic, _type, _qos, _kind, _msg, expect in CASES:
        for name, words in expect.items():
            counts[(name, topic, words)] = counts.get((name, topic, words), 0) + 1
    return counts


def test_malformed_messages_are_refused_with_a_throttled_warning_and_nothing_moves(live):
    live.place('NONE', None)                      # no target: the head has no reason to move
    time.sleep(1.0)
    setpoints_before = len([m for _, m in list(live.setpoints) if m.header.frame_id != 'malformed-test'])
    heard_on_head = live.client.collect(JointState, '/icub/head/command', COMMAND)
    # Matched before the matrix, so "no head command heard" means none was sent.
    assert live.client.wait_for_publisher('/icub/head/command', 15)
    arm_before = live.arm_position()
    publishers = {}
    report, failures = {}, []
    matrix_start = {p.name: len(p.log()) for p in live.processes}

    def warnings(name, topic, words):
        # Lines since the matrix began: the same kind of problem (NaN, then inf) is one
        # warning per throttle period, so an earlier kind's line can stand for a later one.
        new = node_process(live, name).log()[matrix_start[name]:]
        return [line for line in new.splitlines() if words in line and topic.lstrip('/') in line]
    for topic, msg_type, qos, kind, msg, expect in CASES:
        if topic not in publishers:
            publishers[topic] = live.client.publisher(msg_type, topic, qos)
            assert live.client.wait_for_subscriber(publishers[topic], 10), topic
        for _ in range(REPEATS):
            publishers[topic].publish(msg)
            time.sleep(0.02)
        for name, words in expect.items():
            if not wait_for(lambda: warnings(name, topic, words), 8.0):
                failures.append(f'{name} {topic} {kind}: no warning with {words!r} naming the topic')
            report.setdefault(f'{name} {topic}', []).append(kind)
        assert live.alive(), f'after {kind} on {topic}:\n{live.logs()}'
    time.sleep(0.5)
    for (name, topic, words), cases in _expectations().items():
        shown = len(warnings(name, topic, words))
        # One a kind per 5 s; a loaded node can take longer than that over a case's messages.
        if shown > 2 * cases:   # unthrottled, it would be REPEATS (5) a case
            failures.append(f'{name} {topic} {words!r}: {shown} warnings for {cases} kinds x {REPEATS} messages')
    command_pub = live.client.publisher(String, '/grounding/command', COMMAND)
    for kind, msg, reason in COMMAND_CASES:
        first = len(live.deep_statuses)
        command_pub.publish(msg)
        answer = wait_for(lambda: [s for s in statuses_after(live, first) if s['state'] != 'ready'], 10)
        if not answer or answer[0]['state'] != 'rejected' or reason not in answer[0]['reason']:
            failures.append(f'grounding_net /grounding/command {kind}: {answer}')
        elif len(answer[0]['command']) > 120:
            failures.append(f'grounding_net /grounding/command {kind}: echo of {len(answer[0]["command"])} chars')
        report.setdefault('grounding_net /grounding/command', []).append(kind)
    time.sleep(0.5)
    assert live.alive(), live.logs()
    assert not failures, '\n'.join(failures)
    head_commands = [m for _, m in heard_on_head if m.header.frame_id != 'malformed-test']  # not ours
    assert not head_commands, 'the head was commanded'
    setpoints = [m for _, m in list(live.setpoints) if m.header.frame_id != 'malformed-test']  # not ours
    assert len(setpoints) == setpoints_before, 'an arm set-point went out'
    # The bridge's own joint states (not ours) show the arm where it was.
    time.sleep(0.3)
    assert float(np.abs(live.arm_position() - arm_before).max()) < 0.01
    REPORT.parent.mkdir(parents=True, exist_ok=True)
    REPORT.write_text(json.dumps({'repeats_per_kind': REPEATS, 'kinds': report}, indent=1))
    print(json.dumps({key: len(kinds) for key, kinds in report.items()}))


# --- joint limits across everything this module ran ----------------------------------------
def test_no_joint_state_exceeded_the_urdf_limits(live):
    monitor = live.monitor
    assert monitor.checked > 100, monitor.checked      # the full stream, across all commands above
    print(json.dumps({'joint_states_checked': monitor.checked, 'values_checked': monitor.values,
                      'worst_beyond_limit_rad': monitor.worst}))
    assert not monitor.violations, monitor.violations
