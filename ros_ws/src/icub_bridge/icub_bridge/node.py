"""icub_bridge: the simulated iCub (PyBullet) on ROS 2 topics, the paper's "iCub Module".

Publishes /icub/joint_states and the head camera; takes joint set-points for the right arm
and the neck, and /sim/object strings that put a tool on the table. The node only wires
topics, parameters and QoS to BridgeCore (simulation.py); a bad message gets one log line
and changes nothing.
"""
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import String

from icub_sim.render_process import RenderError

from .commands import CommandError
from .conversion import (ConversionError, camera_info_msg, image_to_msg, joint_command_from_msg,
                         joint_state_msg)
from .simulation import NECK_ZERO, BridgeConfig, BridgeCore, home_arm_positions

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
RENDER_RESTART_PERIOD_S = 5.0


class ICubBridge(Node):
    def __init__(self):
        super().__init__('icub_bridge')
        home, home_source = home_arm_positions(self.declare_parameter('dataset_path', '').value)
        config = BridgeConfig(
            model=self.declare_parameter('model', 'iCubGazeboV2_7').value,
            lexicon_path=self.declare_parameter('lexicon_path', '').value or None,
            start_arm=tuple(self.declare_parameter('start_arm', list(home)).value),
            start_neck=tuple(self.declare_parameter('start_neck', list(NECK_ZERO)).value),
            arm_duration=self.declare_parameter('arm_move_time', 1.0).value,
            neck_duration=self.declare_parameter('neck_move_time', 0.75).value,
            camera_period=1.0 / self._rate('camera_rate', 15.0),
            cull_hidden=self.declare_parameter('cull_hidden_meshes', True).value)
        control_rate = self._rate('control_rate', 100.0)
        joint_state_rate = self._rate('joint_state_rate', 100.0)
        self.camera_frame = self.declare_parameter('camera_frame_id', 'head_camera_optical').value
        topics = {key: self.declare_parameter(f'{key}_topic', default).value for key, default in (
            ('joint_states', '/icub/joint_states'), ('image', '/icub/camera/image_raw'),
            ('camera_info', '/icub/camera/camera_info'), ('arm_command', '/icub/right_arm/command'),
            ('head_command', '/icub/head/command'), ('object', '/sim/object'),
            ('grasp', '/icub/right_hand/grasp'))}

        self.core = BridgeCore.create(config)
        self.intrinsics = self.core.world.camera.intrinsics
        self._render_failed_at = None

        self.joint_pub = self.create_publisher(JointState, topics['joint_states'], qos_profile_sensor_data)
        self.image_pub = self.create_publisher(Image, topics['image'], qos_profile_sensor_data)
        self.info_pub = self.create_publisher(CameraInfo, topics['camera_info'], qos_profile_sensor_data)
        self.create_subscription(JointState, topics['arm_command'],
                                 lambda msg: self._on_joint_command(msg, self.core.command_arm,
                                                                    topics['arm_command']), COMMAND_QOS)
        self.create_subscription(JointState, topics['head_command'],
                                 lambda msg: self._on_joint_command(msg, self.core.command_neck,
                                                                    topics['head_command']), COMMAND_QOS)
        self.create_subscription(String, topics['object'],
                                 lambda msg: self._on_object(msg, topics['object']), COMMAND_QOS)
        self.create_subscription(String, topics['grasp'],
                                 lambda msg: self._on_grasp(msg, topics['grasp']), COMMAND_QOS)
        self.create_timer(1.0 / control_rate, self._on_control_tick)
        self.create_timer(1.0 / joint_state_rate, self._publish_joint_state)
        if config.start_arm == tuple(home):
            self.get_logger().info(f'start pose: the hand at home, from the {home_source}')
        self.get_logger().info(
            f'simulating {config.model}: joint states at {joint_state_rate:g} Hz, camera at '
            f'{1.0 / config.camera_period:g} Hz, physics in real time at 240 Hz')

    def _rate(self, name, default):
        rate = self.declare_parameter(name, default).value
        if not rate > 0:
            raise ValueError(f'parameter {name} must be a positive rate in Hz, got {rate}')
        return rate

    # --- timers -------------------------------------------------------------------------
    def _on_control_tick(self):
        now = time.monotonic()
        self.core.advance(now)
        self._service_camera(now)

    def _publish_joint_state(self):
        names, positions, velocities = self.core.joint_state()
        self.joint_pub.publish(joint_state_msg(names, positions, velocities,
                                               self.get_clock().now().to_msg()))

    def _service_camera(self, now):
        if self._render_failed_at is not None:
            if now - self._render_failed_at < RENDER_RESTART_PERIOD_S:
                return
            self.get_logger().warning('restarting the render worker')
            self.core.restart_renderer()
            self._render_failed_at = None
        try:
            frame = self.core.service_camera(now, self.get_clock().now().to_msg())
        except RenderError as err:
            self.get_logger().error(f'camera: {err}; no frames until the render worker restarts')
            self._render_failed_at = now
            return
        if frame is not None:
            self.image_pub.publish(image_to_msg(frame.rgb, frame.tag, self.camera_frame))
            self.info_pub.publish(camera_info_msg(self.intrinsics, frame.tag, self.camera_frame))

    # --- subscriptions ------------------------------------------------------------------
    def _on_joint_command(self, msg, apply, topic):
        try:
            command = apply(*joint_command_from_msg(msg))
        except (ConversionError, CommandError) as err:
            self.get_logger().error(f'rejected {topic}: {err}; nothing changed')
            return
        for warning in command.warnings:
            self.get_logger().warning(f'{topic}: {warning}')

    def _on_object(self, msg, topic):
        try:
            command = self.core.place_object(msg.data)
        except (CommandError, ValueError, KeyError) as err:
            self.get_logger().error(f'rejected {topic} {msg.data!r}: {err}; nothing changed')
            return
        if command.tool is None:
            self.get_logger().info('table cleared')
        else:
            self.get_logger().info(f'placed {command.tool} on the table')

    def _on_grasp(self, msg, topic):
        try:
            outcome = self.core.grip(msg.data)
        except CommandError as err:
            self.get_logger().error(f'rejected {topic} {msg.data!r}: {err}; nothing changed')
            return
        self.get_logger().info(f'{topic}: {outcome}')

    def destroy_node(self):
        self.core.close()
        return super().destroy_node()


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = ICubBridge()
        except ValueError as err:  # a bad parameter or lexicon: say which, no traceback
            rclpy.logging.get_logger('icub_bridge').fatal(str(err))
            return 2
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
