"""The whole graph on a "real" robot: icub_real_adapter in the bridge's place (GraphConfig
robot='real', as scripts/run_graph.sh --robot real), the detector, tracker, network, viewer and
recorder, all against the STAND-IN driver fake_controlboard_nws (the real yarp-devices-ros2
cannot run here). One graph for the module; the stand-in is killed in the last test."""
from __future__ import annotations

import json
import math
import os
import signal
import time

import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT, VENV_BIN, NodeProcess, wait_for
from sensor_msgs.msg import Image, JointState, TimeReference
from std_msgs.msg import String

from icub_graph.client import GraphClient
from icub_graph.launch import GraphConfig
from icub_graph.supervisor import Supervisor
from icub_real_adapter.adapter import COMMANDED, SERVICES
from icub_recorder.episode_reader import Episode
from icub_ros import qos
from icub_ros.topics import CLOCK, GRAPH_TOPICS
from icub_sim.joint_commands import urdf_limits
from icub_sim.robot import DEFAULT_MODEL

pytestmark = pytest.mark.graph
STAND_IN = ROOT / 'tests' / 'real_robot' / 'fake_controlboard_nws.py'
PREFIX = '/icub/control'
LIMITS = urdf_limits(DEFAULT_MODEL, COMMANDED)


class RealGraph:
    def __init__(self, env, logs):
        self.logs_dir, self.motor_log = logs, logs / 'motor.jsonl'
        self.recording, ready = logs / 'real.mcap', logs / 'recorder.ready'
        self.stand_in = NodeProcess(str(VENV_BIN / 'python'), env, [
            str(STAND_IN), '--ros-args', '-p', f'msgs_name:={PREFIX}', '-p', 'tool:=KNIFE',
            '-p', f'motor_log:={self.motor_log}'], logs, name='fake_controlboard_nws')
        self.graph = Supervisor(GraphConfig(checkpoint=str(default_checkpoint()), robot='real'), env, logs,
                                max_restarts=None, say=lambda line: None)
        self.graph.start()
        self.viewer = NodeProcess('icub_viewer', env, ['--ros-args', '-p', 'port:=0'], logs)
        # Every topic of the graph but /clock: a real robot has no simulated time.
        topics = [name for name in GRAPH_TOPICS if name != CLOCK]
        self.recorder = NodeProcess('icub_record', env, ['-o', str(self.recording), '--ready-file', str(ready),
                                                         *topics], logs, name='recorder')
        self.ready_file = ready
        self.client = GraphClient('real_robot_test')
        self.joints = self.client.collect(JointState, '/icub/joint_states', qos.SENSOR_SUBSCRIBER, keep=50)
        self.images = self.client.collect(Image, '/icub/camera/image_raw', qos.SENSOR_SUBSCRIBER, keep=5)
        self.joint_refs = self.client.collect(TimeReference, '/icub/joint_states/time_reference', keep=20)
        self.image_refs = self.client.collect(TimeReference, '/icub/camera/time_reference', keep=5)
        self.arm_pub = self.client.publisher(JointState, '/icub/right_arm/command')

    def wait_up(self, timeout=150.0):
        node = self.client.node
        up = lambda: (set(self.graph.nodes) | {'icub_viewer'} <= set(node.get_node_names())  # noqa: E731
                      and self.joints and self.images and self.client.features and self.ready_file.exists()
                      and node.count_subscribers('/icub/joint_states') >= 5)
        if not wait_for(lambda: up() and self.client.wait_ready(0), timeout):
            seen = dict(nodes=sorted(node.get_node_names()), joints=len(self.joints), images=len(self.images),
                        features=len(self.client.features), recorder_ready=self.ready_file.exists(),
                        joint_readers=node.count_subscribers('/icub/joint_states'), ready=self.client.ready_count())
            raise AssertionError(f'the graph did not come up on the stand-in: {seen}\n' + self.logs())
        assert self.client.wait_for_subscriber(self.arm_pub, 30, 'icub_real_adapter')

    def motor_commands(self) -> list[dict]:
        if not self.motor_log.exists():
            return []
        return [json.loads(line) for line in self.motor_log.read_text().splitlines() if line.strip()]

    def adapter_log(self) -> str:
        return self.graph.processes['icub_real_adapter'].log()

    def logs(self) -> str:
        return f'--- stand-in ---\n{self.stand_in.log()[-3000:]}\n{self.graph.logs()}'

    def close(self):
        self.client.close()
        for process in (self.recorder, self.viewer, self.stand_in):
            process.stop()
        self.graph.stop()


@pytest.fixture(scope='module')
def real(ros_env, ros_context, tmp_path_factory):
    graph = RealGraph(ros_env, tmp_path_factory.mktemp('real_robot'))
    try:
        graph.wait_up()
        yield graph
    finally:
        graph.close()


def test_the_adapter_set_the_mode_and_restamps_what_the_driver_sends(real):
    assert 'driving the real iCub at /icub/control in POSITION' in real.adapter_log()
    services = dict(real.client.node.get_service_names_and_types())
    for name in SERVICES:
        assert f'{PREFIX}/{name}' in services, sorted(services)
    images, joints = real.images[-1][1], real.joints[-1][1]
    assert images.header.stamp.sec > 0 and joints.header.stamp.sec > 0        # not the driver's 0 ...
    assert abs(joints.header.stamp.sec - time.time()) < 60                       # ... on the graph's clock
    assert wait_for(lambda: real.joint_refs and real.image_refs, 10)
    image_ref, joint_ref = real.image_refs[-1][1], real.joint_refs[-1][1]
    assert (image_ref.time_ref.sec, image_ref.time_ref.nanosec) == (0, 0)     # what the driver said, kept
    assert joint_ref.time_ref.sec < 10_000 and joint_ref.header.stamp.sec > 1e9  # the board's own clock


def test_use_knife_is_executed_as_chop_on_the_robot(real):
    before = len(real.motor_commands())
    statuses = real.client.say('USE KNIFE', 40)
    assert statuses and statuses[0]['state'] == 'accepted', (statuses, real.logs())
    assert statuses[-1]['state'] == 'done' and statuses[-1]['nearest_action'] == 'CHOP', statuses
    arm = [c for c in real.motor_commands()[before:] if 'r_elbow' in c['targets']]
    assert len(arm) >= 12, 'each of the 12 steps reaches the arm as a Position'
    assert all(c['kind'] == 'position' for c in arm)


def test_a_bad_command_reaches_no_motor(real):
    before = len(real.motor_commands())
    for names, positions in ((['r_elbow'], [math.nan]), (['r_elbow', 'r_pinky'], [0.9, 0.1]),
                             (['r_elbow', 'r_wrist_yaw'], [0.9]), (['r_elbow'], [9.0])):
        real.arm_pub.publish(JointState(name=names, position=positions))
    upper = LIMITS['r_elbow'][1]
    assert wait_for(lambda: any(c['targets'].get('r_elbow') == upper for c in real.motor_commands()[before:]), 10)
    time.sleep(0.5)
    log = real.adapter_log()
    for why in ('non-finite position(s): r_elbow=nan', "unknown joint(s) 'r_pinky'", '2 names but 1 positions'):
        assert why in log, log[-3000:]
    for command in real.motor_commands():   # the whole run: the network's, the tracker's and these
        for name, value in command['targets'].items():
            low, high = LIMITS[name]
            assert math.isfinite(value) and low <= value <= high, command
    assert not [c for c in real.motor_commands()[before:] if 'r_pinky' in c['targets']
                or c['targets'].get('r_elbow') == 0.9]


def test_a_placement_is_refused_with_the_reason(real):
    real.client.place_pub.publish(String(data='HAMMER'))
    assert wait_for(lambda: "refused sim/object 'HAMMER'" in real.adapter_log(), 10), real.adapter_log()[-2000:]
    assert 'the table is set by hand' in real.adapter_log()


def test_the_recorder_and_viewer_ran_on_the_adapters_topics(real):
    assert real.viewer.alive() and real.recorder.alive()
    assert real.recorder.stop() == 0, real.recorder.log()
    counts = Episode.open(real.recording).counts
    assert counts.get('/icub/joint_states', 0) > 100 and counts.get('/icub/camera/image_raw', 0) > 5, counts
    assert counts.get('/icub/right_arm/command', 0) >= 12, counts


def test_killing_the_driver_mid_command_ends_the_command_aborted_with_the_reason(real):
    text = 'USE [driver killed] KNIFE'
    since = real.client.send(text)
    mine = lambda: real.client.statuses_of(text, since)  # noqa: E731
    assert wait_for(lambda: any(s['state'] == 'executing' for s in mine()), 30), (mine(), real.logs())
    os.kill(real.stand_in.pid, signal.SIGKILL)
    final = wait_for(lambda: [s for s in mine() if s['state'] in ('done', 'aborted', 'rejected')], 15)
    assert final and final[0]['state'] == 'aborted', mine()
    assert 'no joint states' in final[0]['reason'], final
    assert real.graph.alive(), 'the adapter and the graph outlive their driver'


@pytest.mark.parametrize('offered, modes_reply, says', [
    ([n for n in COMMANDED if n not in ('r_elbow', 'neck_yaw')], 'OK', 'no joint(s) r_elbow, neck_yaw'),
    (list(COMMANDED), 'INVALID', "set_modes POSITION answered 'INVALID'"),
])
def test_a_driver_the_adapter_cannot_use_stops_it_with_one_line(ros_env, ros_context, tmp_path, offered,
                                                                modes_reply, says):
    """A bare driver of services only (no stand-in robot): what the adapter's start-up reads."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from yarp_control_msgs.srv import GetJointsNames, SetControlModes

    def names(request, response):
        response.names, response.response = offered, 'OK'
        return response

    def set_modes(request, response):
        response.response = modes_reply
        return response
    driver = Node('bare_driver')
    prefix = f'/bare{os.getpid()}'
    driver.create_service(GetJointsNames, f'{prefix}/get_joints_names', names)
    driver.create_service(SetControlModes, f'{prefix}/set_modes', set_modes)
    executor = SingleThreadedExecutor()
    executor.add_node(driver)
    adapter = NodeProcess('icub_real_adapter', ros_env, ['--ros-args', '-p', f'driver_prefix:={prefix}',
                                                         '-p', 'driver_timeout:=20.0'], tmp_path)
    try:
        deadline = time.monotonic() + 60
        while adapter.alive() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert adapter.process.wait(5) == 2, adapter.log()
        lines = [line for line in adapter.log().splitlines() if line.strip()]
        assert len(lines) == 1 and 'cannot start' in lines[0] and says in lines[0], lines
    finally:
        adapter.stop()
        executor.shutdown()
        driver.destroy_node()
