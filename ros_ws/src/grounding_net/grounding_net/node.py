"""grounding_net: the paper's Neural Network Model as a ROS 2 node.

Verbal commands arrive on /grounding/command. A command is parsed against the lexicon and
accepted only when the robot is idle, a tool is in view and joint states are flowing; the
tool's features are latched at that moment, so the tool moving in the hand cannot change
the meaning of the words mid-action. The network then runs closed-loop on the robot: one
step per `step_period`, reading the measured arm joints and publishing the next set-point.
Every state change goes out on /grounding/status as one JSON object.
"""
from __future__ import annotations

import json
import sys
import time

import numpy as np
import rclpy
import rclpy.time
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String

from icub_sim.lexicon import repo_root
from icub_sim.robot import ARM_JOINTS

from grounding_lab.checkpoint import CheckpointError
from grounding_lab.data import DatasetError, load_dataset
from .live import Execution, LiveNetwork
from .user_commands import RELIABLE, STATUS_QOS
from .verbal_command import CommandError, parse_command

FEATURE_COUNT = 16


class GroundingNode(Node):
    def __init__(self):
        super().__init__('grounding_net')
        root = repo_root()
        self.checkpoint_path = self.declare_parameter('checkpoint', str(root / 'runs/default/checkpoint.pt')).value
        self.dataset_path = self.declare_parameter('dataset', str(root / 'data/dataset_v1.json')).value
        self.seed = self.declare_parameter('seed', 'best').value
        self.step_period = float(self.declare_parameter('step_period', 0.3).value)
        self.feature_timeout = float(self.declare_parameter('feature_timeout', 2.0).value)
        self.joint_timeout = float(self.declare_parameter('joint_timeout', 1.0).value)
        self.topics = {name: self.declare_parameter(f'{name}_topic', default).value for name, default in (
            ('command', '/grounding/command'), ('words', '/grounding/words'),
            ('status', '/grounding/status'), ('joint_states', '/icub/joint_states'),
            ('features', '/object_detector/features'), ('arm_command', '/icub/right_arm/command'),
            ('grasp', '/icub/right_hand/grasp'))}
        self.live: LiveNetwork | None = None
        self.execution: Execution | None = None
        self.execution_text = ''
        self.arm_joints_stamp_ns = 0
        self.features: tuple[float, np.ndarray | None] = (0.0, None)
        self.arm_joints: tuple[float, np.ndarray | None] = (0.0, None)

    def load_model(self) -> None:
        """Raises CheckpointError / DatasetError with a message that names the file and why."""
        dataset = load_dataset(self.dataset_path)
        self.live = LiveNetwork.from_files(self.checkpoint_path, dataset, seed=_seed_value(self.seed))
        self.get_logger().info(f'loaded {self.checkpoint_path} (seed {self.seed}), dataset {self.dataset_path}')

    def connect(self) -> None:
        self.arm_publisher = self.create_publisher(JointState, self.topics['arm_command'], RELIABLE)
        self.grasp_publisher = self.create_publisher(String, self.topics['grasp'], RELIABLE)
        self.words_publisher = self.create_publisher(String, self.topics['words'], RELIABLE)
        self.status_publisher = self.create_publisher(String, self.topics['status'], STATUS_QOS)
        self.create_subscription(String, self.topics['command'], self.on_command, RELIABLE)
        self.create_subscription(JointState, self.topics['joint_states'], self.on_joint_states,
                                 qos_profile_sensor_data)
        self.create_subscription(Float32MultiArray, self.topics['features'], self.on_features, RELIABLE)
        self.step_timer = self.create_timer(self.step_period, self.on_step)

    # --- inputs --------------------------------------------------------------------------
    def on_joint_states(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if all(name in index for name in ARM_JOINTS) and len(msg.position) == len(msg.name):
            first = self.arm_joints[1] is None
            self.arm_joints = (time.monotonic(), np.array([msg.position[index[n]] for n in ARM_JOINTS]))
            self.arm_joints_stamp_ns = rclpy.time.Time.from_msg(msg.header.stamp).nanoseconds
            if first:  # clients can wait for this instead of guessing when the robot is heard
                self.publish_status('ready', '')

    def on_features(self, msg: Float32MultiArray) -> None:
        values = np.asarray(msg.data, dtype=float)
        if values.size == 0:
            self.features = (time.monotonic(), None)  # the detector says: no tool in view
        elif values.size == FEATURE_COUNT and np.all(np.isfinite(values)):
            self.features = (time.monotonic(), np.round(values))
        else:
            self.get_logger().warning(f'ignoring features of {values.size} values (expected {FEATURE_COUNT})')

    def on_command(self, msg: String) -> None:
        text = msg.data
        try:
            command = parse_command(text, self.live.action_words, self.live.object_words)
            features, joints = self.check_ready()
        except CommandError as err:
            self.publish_status('rejected', text, reason=str(err))
            return
        self.execution = self.live.start(command, features)
        self.execution_text = text
        self.publish_status('accepted', text, words=command.text, grip=self.execution.grip,
                            steps=self.execution.steps)
        self.grasp_publisher.publish(String(data=self.execution.grip))
        self.take_step(joints)  # the first set-point goes out now, not a period later
        # The next step a whole period from now: a free-running timer could tick at once,
        # before the arm has moved towards the first set-point.
        self.step_timer.reset()

    def check_ready(self):
        if self.execution is not None:
            raise CommandError(f'busy: executing "{self.execution.command.text}" (step '
                               f'{self.execution.step} of {self.execution.steps}); send it again when done')
        now = time.monotonic()
        stamp, features = self.features
        if features is None or now - stamp > self.feature_timeout:
            raise CommandError('no tool in view: the object detector reports no features; '
                               'place a tool (scripts/place.sh KNIFE)')
        stamp, joints = self.arm_joints
        if joints is None or now - stamp > self.joint_timeout:
            raise CommandError('no joint states from the robot on ' + self.topics['joint_states'])
        return features, joints

    # --- stepping ------------------------------------------------------------------------
    def on_step(self) -> None:
        if self.execution is None:
            return
        _stamp, joints = self.arm_joints
        if self.execution.finished_stepping:
            self.finish(joints)
        else:
            self.take_step(joints)

    def take_step(self, joints) -> None:
        started = time.perf_counter()
        setpoint = self.live.advance(self.execution, joints)
        net_step_ms = (time.perf_counter() - started) * 1e3
        self.publish_setpoint(setpoint)
        # From the bridge stamping the joint state to this set-point going out (same clock:
        # one machine), transport included: the loop's latency.
        joint_state_age_ms = (self.get_clock().now().nanoseconds - self.arm_joints_stamp_ns) * 1e-6
        self.publish_status('executing', self.execution_text, words=self.execution.command.text,
                            step=self.execution.step, steps=self.execution.steps,
                            net_step_ms=round(net_step_ms, 3),
                            joint_state_to_setpoint_ms=round(joint_state_age_ms, 3))

    def publish_setpoint(self, positions) -> None:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(ARM_JOINTS)
        msg.position = [float(v) for v in positions]
        self.arm_publisher.publish(msg)

    def finish(self, joints) -> None:
        summary = self.live.finish(self.execution, joints)
        self.grasp_publisher.publish(String(data='release'))
        self.publish_setpoint(self.live.home)  # the next command starts where the data did
        self.words_publisher.publish(String(data=summary['words_out']))
        self.publish_status('done', self.execution_text, words=self.execution.command.text, **summary)
        self.execution = None

    def publish_status(self, state: str, command: str, **fields) -> None:
        status = {'state': state, 'command': command, 'stamp': time.time(), **fields}
        self.status_publisher.publish(String(data=json.dumps(status)))
        if state == 'rejected':
            self.get_logger().warning(f'rejected {command!r}: {fields.get("reason")}')
        elif state != 'executing':
            self.get_logger().info(f'{state} {command!r}' + (
                f' -> {fields["nearest_action"]}' if 'nearest_action' in fields else ''))


def _seed_value(seed):
    return 'best' if str(seed) == 'best' else int(seed)


def main(args=None):
    rclpy.init(args=args)
    node = GroundingNode()
    try:
        node.load_model()
    except (CheckpointError, DatasetError) as err:
        node.get_logger().fatal(f'cannot start: {err}')
        node.destroy_node()
        rclpy.try_shutdown()
        sys.exit(1)
    node.connect()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
