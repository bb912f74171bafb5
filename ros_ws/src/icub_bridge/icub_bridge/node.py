"""icub_bridge: the simulated iCub (PyBullet) on ROS 2 topics, the paper's "iCub Module".

Publishes /icub/joint_states and the head camera; takes joint set-points for the right arm
and the neck, and /sim/object strings that put a tool on the table. The node only wires
topics, parameters and QoS to BridgeCore (simulation.py); a bad message gets one log line
and changes nothing.
"""
import dataclasses
import re
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import String

from icub_ros import paths, qos
from icub_ros.images import camera_info_msg, image_msg
from icub_ros.node_main import StartupError, main_for
from icub_ros.params import declare
from icub_ros.stamps import stamp_from_seconds
from icub_sim.render_process import RenderError
from icub_sim.robot import DEFAULT_MODEL

from .commands import RobotCommandError
from .conversion import ConversionError, joint_command_from_msg, joint_state_msg
from .simulation import MAX_RENDER_WORKERS, NECK_ZERO, BridgeConfig, BridgeCore, Pacer, home_arm_positions

RENDER_RESTART_PERIOD_S = 5.0
REFUSAL_PERIOD_S = 5.0


class ICubBridge(Node):
    def __init__(self):
        super().__init__('icub_bridge')
        param = lambda name, default, text, **kw: declare(self, name, default, text, **kw)  # noqa: E731
        dataset_path = param('dataset_path', '', 'data set whose recorded home pose the arm starts in; '
                             'empty: the installed data/dataset_v1.json')
        home, home_source = home_arm_positions(dataset_path or paths.share_file('icub_bridge', paths.DATASET))
        config = BridgeConfig(
            model=param('model', DEFAULT_MODEL, 'icub-models robot to simulate'),
            lexicon_path=param('lexicon_path', '', 'lexicon JSON with the tools; empty: the installed one')
            or str(paths.share_file('icub_bridge', paths.LEXICON)),
            start_arm=tuple(param('start_arm', list(home), 'rad: the 7 right-arm joints at start')),
            start_neck=tuple(param('start_neck', list(NECK_ZERO), 'rad: neck pitch, roll, yaw at start')),
            arm_duration=param('arm_move_time', 1.0, 's: the arm reaches a set-point in this', minimum=0.0),
            neck_duration=param('neck_move_time', 0.75, 's: the neck reaches a set-point in this', minimum=0.0),
            camera_period=1.0 / param('camera_rate', 15.0, 'Hz: camera frames', minimum=0.1, maximum=240.0),
            cull_hidden=param('cull_hidden_meshes', True, 'skip meshes the eye cannot see when rendering'),
            renderer=param('renderer', BridgeConfig.renderer,
                           "camera renderer: 'egl' (PyBullet's EGL plugin on Mesa) or 'tiny' (TinyRenderer)"),
            render_workers=param('render_workers', BridgeConfig.render_workers,
                                 'render processes drawing alternate frames (2 for a 30 Hz camera)',
                                 minimum=1, maximum=MAX_RENDER_WORKERS),
            real_time_factor=param('real_time_factor', 1.0, 'simulated seconds per wall second (0.5: half '
                                   'speed); rates below are per simulated second', minimum=0.01, maximum=100.0))
        # Rates are per simulated second: at half speed the camera and the joint stream go out
        # half as often on the wall clock, and as often as ever in the graph's (sim) time.
        config = dataclasses.replace(config, camera_period=config.camera_period / config.real_time_factor)
        control_rate = param('control_rate', 100.0, 'Hz: the control tick (physics, the joint state when due, '
                             'the camera); it ticks at joint_state_rate where that is faster', minimum=1.0,
                             maximum=1000.0)
        joint_state_rate = param('joint_state_rate', 100.0, 'Hz: icub/joint_states', minimum=1.0, maximum=1000.0)
        self.camera_frame = param('camera_frame_id', 'head_camera_optical', 'frame_id of the camera images')
        try:
            self.core = BridgeCore.create(config)
        except ValueError as err:  # a bad start pose or lexicon: say which
            raise StartupError(str(err)) from err
        self.intrinsics = self.core.world.camera.intrinsics
        self._render_failed_at = None
        self._refused_at: dict = {}

        # A driver publishes its streams reliable (REP-2003): best-effort and reliable
        # subscribers can both connect.
        self.joint_pub = self.create_publisher(JointState, 'icub/joint_states', qos.JOINT_STATE_PUBLISHER)
        self.image_pub = self.create_publisher(Image, 'icub/camera/image_raw', qos.SENSOR_PUBLISHER)
        self.info_pub = self.create_publisher(CameraInfo, 'icub/camera/camera_info', qos.SENSOR_PUBLISHER)
        for topic, apply in (('icub/right_arm/command', self.core.command_arm),
                             ('icub/head/command', self.core.command_neck)):
            self.create_subscription(JointState, topic, self._joint_command_handler(apply, topic), qos.COMMAND)
        self.create_subscription(String, 'sim/object', self._on_object, qos.COMMAND)
        self.create_subscription(String, 'icub/right_hand/grasp', self._on_grasp, qos.COMMAND)
        # /clock is the physics time (REP's simulated time): nodes with use_sim_time follow it.
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', qos.SENSOR_PUBLISHER)
        self.sim_stamps = bool(self.get_parameter('use_sim_time').value)
        # The bridge drives physics from the wall clock, so its own timers must not wait for
        # the sim time they make (with use_sim_time, ROS-clock timers would never fire).
        # One timer, not one per stream: each wake-up of this executor costs the machine a
        # rebuilt wait set, and the joint state then goes out right after the physics it shows.
        # It ticks at the faster of the two rates; the joint states are paced inside it.
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        joint_state_period = 1.0 / (joint_state_rate * config.real_time_factor)
        tick_period = min(1.0 / control_rate, joint_state_period)
        self.joint_states_due = Pacer(joint_state_period, tick_period).due
        self.create_timer(tick_period, self._on_control_tick, clock=wall)
        if config.start_arm == tuple(home):
            self.get_logger().info(f'start pose: the hand at home, from the {home_source}')
        self.get_logger().info(
            f'simulating {config.model}: joint states at {joint_state_rate:g} Hz, camera at '
            f'{1.0 / (config.camera_period * config.real_time_factor):g} Hz, physics at 240 Hz, '
            f'{config.real_time_factor:g} x real time, /clock from physics'
            f'{", stamps in sim time" if self.sim_stamps else ""}')

    # --- timers -------------------------------------------------------------------------
    def _stamp(self):
        """Now in the graph's time: physics time with use_sim_time (what /clock says), else
        the node's clock."""
        return stamp_from_seconds(self.core.sim_time) if self.sim_stamps else self.get_clock().now().to_msg()

    def _on_control_tick(self):
        now = time.monotonic()
        stepped = self.core.advance(now)
        if self.joint_states_due(now):  # first: the control loop's input, before the camera's work
            self._publish_joint_state()
        if stepped:
            self.clock_pub.publish(ClockMsg(clock=stamp_from_seconds(self.core.sim_time)))
        self._service_camera(now)

    def _publish_joint_state(self):
        names, positions, velocities = self.core.joint_state()
        self.joint_pub.publish(joint_state_msg(names, positions, velocities, self._stamp()))

    def _service_camera(self, now):
        if self._render_failed_at is not None:
            if now - self._render_failed_at < RENDER_RESTART_PERIOD_S:
                return
            self.get_logger().warning('restarting the render worker')
            self.core.restart_renderer()
            self._render_failed_at = None
        try:
            frame = self.core.service_camera(now, self._stamp())
        except RenderError as err:
            self.get_logger().error(f'camera: {err}; no frames until the render worker restarts')
            self._render_failed_at = now
            return
        if frame is not None:
            self.image_pub.publish(image_msg(frame.rgb, frame.tag, self.camera_frame))
            self.info_pub.publish(camera_info_msg(self.intrinsics, frame.tag, self.camera_frame))

    # --- subscriptions ------------------------------------------------------------------
    def _joint_command_handler(self, apply, topic):
        def on_joint_command(msg):
            try:
                command = apply(*joint_command_from_msg(msg))
            except (ConversionError, RobotCommandError) as err:
                self._refuse(topic, err, f'rejected {topic}: {err}; nothing changed')
                return
            for warning in command.warnings:
                self.get_logger().warning(f'{topic}: {warning}')
        return on_joint_command

    def _on_object(self, msg, topic='sim/object'):
        try:
            command = self.core.place_object(msg.data)
        except (RobotCommandError, ValueError, KeyError) as err:
            self._refuse(topic, err, f'rejected {topic} {msg.data[:80]!r}: {err}; nothing changed')
            return
        if command.tool is None:
            self.get_logger().info('table cleared')
        else:
            self.get_logger().info(f'placed {command.tool} on the table')

    def _on_grasp(self, msg, topic='icub/right_hand/grasp'):
        try:
            outcome = self.core.grip(msg.data)
        except RobotCommandError as err:
            self._refuse(topic, err, f'rejected {topic} {msg.data[:80]!r}: {err}; nothing changed')
            return
        self.get_logger().info(f'{topic}: {outcome}')

    def _refuse(self, topic, err, text):
        # Once per REFUSAL_PERIOD_S per topic and kind of problem: a stream of bad messages
        # must not flood the log, and a huge one is not echoed in full.
        key = (topic, re.sub(r'[\d.]+', '#', str(err))[:40])
        now = time.monotonic()
        if now - self._refused_at.get(key, -1e9) >= REFUSAL_PERIOD_S:
            self._refused_at[key] = now
            self.get_logger().error(text if len(text) <= 400 else f'{text[:400]}... ({len(text)} characters)')

    def destroy_node(self):
        self.core.close()
        return super().destroy_node()


main = main_for(ICubBridge, 'icub_bridge', realtime_path=True)
