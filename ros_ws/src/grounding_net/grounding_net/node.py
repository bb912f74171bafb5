"""grounding_net: the paper's Neural Network Model as a ROS 2 node.

Wiring only: verbal commands, joint states and the detector's features go to the pure
CommandRunner (runner.py) with the time they arrived; the effects it answers with go out as
set-points, grasps, words and one JSON status per state change. A step timer drives the
network closed loop on the robot: a step is due `step_period` after the last one, once the
arm has reached its set-point (runner.py says why). A slow timer asks swap.py whether the
checkpoint was replaced on disk; a model it passes runs from the next command on.
"""
from __future__ import annotations

import json
import re
import time

from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String

from grounding_lab.data import DatasetError, load_dataset
from icub_ros import paths, qos
from icub_ros.node_main import StartupError, main_for
from icub_ros.params import declare
from icub_ros.stamps import stamp_seconds
from icub_ros.throttle import ThrottledWarnings
from icub_sim.features import FEATURE_COUNT
from icub_sim.robot import ARM_JOINTS

from .live import CheckpointError, LiveNetwork
from .runner import CommandRunner, Grasp, InputError, RunnerConfig, Setpoint, Status, Words
from .swap import ModelWatch, Refused, Swapped, dataset_path, load_checked, model_identity

NUMBERS = re.compile(r'[\d.]+')
TICK_PERIOD_S = 0.02  # how often the runner is asked whether a step is due
# How often the checkpoint's files are looked at (a few stat calls): a replaced model runs
# from the first command 1-2 polls after the rename (swap.py waits one poll for the writer).
MODEL_POLL_S = 1.0


class GroundingNode(Node):
    def __init__(self):
        super().__init__('grounding_net')
        param = lambda name, default, text, **kw: declare(self, name, default, text, **kw)  # noqa: E731
        checkpoint = param('checkpoint', '', 'trained model (.pt, its exported .npz beside it); '
                           'empty: the installed models/default.pt') or str(
            paths.share_file('grounding_net', paths.SHIPPED_MODEL))
        dataset = param('dataset', '', 'data set with the lexicon and the trained trajectories; '
                        'empty: the installed data/dataset_v1.json') or str(
            paths.share_file('grounding_net', paths.DATASET))
        seed = param('seed', 'best', "the checkpoint's seed to run: 'best' or a seed number")
        base = RunnerConfig()
        config = RunnerConfig(
            feature_timeout=param('feature_timeout', base.feature_timeout,
                                  's: older features mean no tool in view', minimum=0.0),
            joint_timeout=param('joint_timeout', base.joint_timeout,
                                's: older joint states mean the robot is not heard', minimum=0.0),
            step_period=param('step_period', base.step_period, 's: the shortest time between network steps',
                              minimum=0.02, maximum=10.0),
            reach_tolerance=param('reach_tolerance', base.reach_tolerance,
                                  'rad: a step waits until the arm is this near its last set-point',
                                  minimum=0.0),
            step_timeout=param('step_timeout', base.step_timeout,
                               's: but a step never waits longer than this', minimum=0.0))
        identity = model_identity(checkpoint)  # before loading: a file replaced meanwhile is swapped in
        try:
            seed = 'best' if seed == 'best' else int(seed)
            data = load_dataset(dataset)
            if dataset_path(checkpoint).is_file():   # a grown model (taught words) carries its data set
                live = load_checked(checkpoint, seed, data, len(ARM_JOINTS), FEATURE_COUNT)
            else:
                live = LiveNetwork.from_files(checkpoint, data, seed=seed)
        except (CheckpointError, DatasetError, ValueError) as err:
            raise StartupError(str(err)) from err
        self.get_logger().info(f'loaded {checkpoint} (seed {seed}, model {live.model}), dataset {dataset}')
        self.runner = CommandRunner(live, ARM_JOINTS, config)
        self.model_watch = ModelWatch(
            checkpoint, lambda: load_checked(checkpoint, seed, data, len(ARM_JOINTS), FEATURE_COUNT), identity)
        self._command_heard = None   # perf_counter s: the command in flight was heard then ...
        self._setpoint_sent = 0.0    # ... and the last set-point went out then
        self._warn = ThrottledWarnings(self.get_logger()).warn

        self.arm_publisher = self.create_publisher(JointState, 'icub/right_arm/command', qos.COMMAND)
        self.grasp_publisher = self.create_publisher(String, 'icub/right_hand/grasp', qos.COMMAND)
        self.words_publisher = self.create_publisher(String, 'grounding/words', qos.COMMAND)
        self.status_publisher = self.create_publisher(String, 'grounding/status', qos.STATUS)
        # A placement is a scene change: the features heard before it are the old scene's.
        # Subscribed before the commands, so a placement and a command waiting together are
        # taken in that order.
        self.create_subscription(String, 'sim/object', self.on_scene_change, qos.COMMAND)
        self.create_subscription(String, 'grounding/command', self.on_command, qos.COMMAND_QUEUE)
        self.create_subscription(JointState, 'icub/joint_states', self.on_joint_states, qos.SENSOR_SUBSCRIBER)
        # The detector's target (a blob's centroid) goes out just before the features of the same
        # frame, with the frame's stamp: which scene the next features belong to.
        self.create_subscription(PointStamped, 'object_detector/target', self.on_target, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(Float32MultiArray, 'object_detector/features', self.on_features, qos.LATEST)
        self.create_timer(TICK_PERIOD_S, self.on_tick)
        self.create_timer(MODEL_POLL_S, self.on_model_poll)

    # --- inputs to the runner ----------------------------------------------------------
    def on_joint_states(self, msg: JointState, info=None) -> None:
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        sequence = (info or {}).get('publication_sequence_number')  # a restarted publisher starts again
        try:
            effects = self.runner.on_joint_state(self._now(), list(msg.name), list(msg.position), stamp_ns,
                                                 sequence)
        except InputError as err:
            topic = self.resolve_topic_name('icub/joint_states')
            self._warn(f'joint_states {NUMBERS.sub("#", str(err))[:40]}', f'ignoring a joint state on {topic}: {err}')
            effects = err.effects  # a non-finite state aborts the command in flight
        self.apply(effects)

    def on_target(self, msg: PointStamped) -> None:
        self.runner.on_frame(stamp_seconds(msg.header.stamp))

    def on_features(self, msg: Float32MultiArray) -> None:
        try:
            self.runner.on_features(self._now(), msg.data)
        except ValueError as err:
            self._warn(f'features {NUMBERS.sub("#", str(err))[:40]}',  # one per kind of problem
                       f'ignoring {self.resolve_topic_name("object_detector/features")}: {err}')

    def on_scene_change(self, msg: String) -> None:
        self.runner.on_scene_change(self._now())

    def on_command(self, msg: String) -> None:
        heard = time.perf_counter()
        idle = self.runner.execution is None and self.runner.pending is None
        effects = self.runner.on_command(self._now(), msg.data)
        if idle and (self.runner.execution is not None or self.runner.pending is not None):
            self._command_heard = heard  # this command was taken (now, or waiting for the scene)
        self.apply(effects)

    def on_tick(self) -> None:
        self.apply(self.runner.on_tick(self._now()))

    def on_model_poll(self) -> None:
        outcome = self.model_watch.poll()
        if isinstance(outcome, Swapped):
            self.runner.swap(outcome.live)
            # Not a command's status (no "command"): who replaced the model learns it runs.
            self.status_publisher.publish(String(data=json.dumps(
                {'state': 'model', 'model': outcome.live.model, 'stamp': self._now()})))
            self.get_logger().info(f'model {outcome.live.model} loaded from {self.model_watch.checkpoint}: '
                                   'the next command runs on it')
        elif isinstance(outcome, Refused):
            self.get_logger().warning(f'model not swapped, {self.runner.live.model} keeps serving: {outcome.reason}')

    def _now(self) -> float:
        """The node's ROS clock in seconds: the bridge's physics time with use_sim_time, so
        the step period and the freshness timeouts count simulated seconds."""
        return self.get_clock().now().nanoseconds * 1e-9

    # --- effects out -------------------------------------------------------------------
    def apply(self, effects) -> None:
        for effect in effects:
            if isinstance(effect, Setpoint):
                self.publish_setpoint(effect.positions)
            elif isinstance(effect, Grasp):
                self.grasp_publisher.publish(String(data=effect.grip))
            elif isinstance(effect, Words):
                self.words_publisher.publish(String(data=effect.text))
            elif isinstance(effect, Status):
                self.publish_status(effect)

    def publish_setpoint(self, positions) -> None:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(ARM_JOINTS)
        msg.position = list(positions)
        self.arm_publisher.publish(msg)
        self._setpoint_sent = time.perf_counter()

    def publish_status(self, status: Status) -> None:
        fields = dict(status.fields)
        if status.state == 'executing':
            # From the bridge stamping the joint state to this set-point going out (one
            # machine, one clock), transport included: the loop's latency.
            fields['joint_state_to_setpoint_ms'] = round(
                (self.get_clock().now().nanoseconds - self.runner.joint_stamp_ns) * 1e-6, 3)
            if fields.get('step') == 1 and self._command_heard is not None:
                # The node's share of command -> first set-point (scripts/bench_graph.sh).
                fields['command_to_setpoint_ms'] = round((self._setpoint_sent - self._command_heard) * 1e3, 3)
                self._command_heard = None
        message = {'state': status.state, 'command': status.command, 'stamp': self._now(), **fields}
        self.status_publisher.publish(String(data=json.dumps(message)))
        if status.state in ('rejected', 'aborted', 'dropped'):
            scene = f' ({fields["scene"]})' if 'scene' in fields else ''
            self.get_logger().warning(f'{status.state} {status.command!r}: {fields.get("reason")}{scene}')
        elif status.state != 'executing':
            self.get_logger().info(f'{status.state} {status.command!r}' + (
                f' -> {fields["nearest_action"]}' if 'nearest_action' in fields else ''))


main = main_for(GroundingNode, 'grounding_net', realtime_path=True)
