"""head_tracker: the paper's Head Tracker as a ROS 2 node.

Follows /object_detector/target (pixel centroid) with the neck: gaze shifts on
/icub/head/command (neck_pitch, neck_yaw by name) decided by control.HeadTracker, their goal
angles from gaze.solve_gaze with the iCub's URDF kinematics. The neck angles each frame was
taken with come from /icub/joint_states (by the target's stamp). Wiring only.
"""
import math

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, JointState

from icub_sim.camera import CameraIntrinsics
from icub_sim.robot import NECK_JOINTS, TORSO_JOINTS
from icub_sim.world import TABLE_TOP_Z

from object_detector.eye_kinematics import EyeKinematics
from object_detector.joint_history import JointHistory, stamp_seconds
from object_detector.table_geometry import TablePlane

from .control import HeadTracker, TargetError, TrackerParams
from .gaze import PITCH, YAW, solve_gaze

COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
WARN_PERIOD_S = 5.0


class HeadTrackerNode(Node):
    def __init__(self):
        super().__init__('head_tracker')
        declare = lambda name, default: self.declare_parameter(name, default).value  # noqa: E731
        topics = {key: declare(f'{key}_topic', default) for key, default in (
            ('target', '/object_detector/target'), ('joint_states', '/icub/joint_states'),
            ('camera_info', '/icub/camera/camera_info'), ('command', '/icub/head/command'))}
        base = TrackerParams()
        intrinsics = CameraIntrinsics()
        self.params = TrackerParams(
            centre=(intrinsics.cx, intrinsics.cy),
            deadband_px=declare('deadband_px', base.deadband_px),
            move_duration=declare('move_duration', base.move_duration),
            max_step=declare('max_step', base.max_step),
            min_step=declare('min_step', base.min_step),
            lost_timeout=declare('lost_timeout', base.lost_timeout))
        self.plane_height = declare('table_top_z', TABLE_TOP_Z) + declare('tool_top_height', 0.012)
        self.kinematics = EyeKinematics.load(declare('model', 'iCubGazeboV2_7'))
        limits = {j: self.kinematics.robot.limits(j) for j in (PITCH, YAW)}
        self.plane = TablePlane(intrinsics.matrix(), self.plane_height)
        self.tracker = HeadTracker(self._solve, limits, self.params)
        self.joints = JointHistory(NECK_JOINTS + TORSO_JOINTS)
        self._warned_at: dict[str, float] = {}

        self.command_pub = self.create_publisher(JointState, topics['command'], COMMAND_QOS)
        self.create_subscription(PointStamped, topics['target'], self._on_target, qos_profile_sensor_data)
        self.create_subscription(JointState, topics['joint_states'], self._on_joint_state,
                                 qos_profile_sensor_data)
        self.create_subscription(CameraInfo, topics['camera_info'], self._on_camera_info,
                                 qos_profile_sensor_data)
        self.create_timer(0.05, self._on_tick)
        self.get_logger().info(f'tracking {topics["target"]} with gaze shifts of '
                               f'{self.params.move_duration:g} s on {topics["command"]}')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _solve(self, neck, pixel, centre):
        return solve_gaze(self.kinematics.eye_pose, self.plane, neck, pixel, centre)

    def _on_joint_state(self, msg: JointState):
        self.joints.add(stamp_seconds(msg.header.stamp), list(msg.name), list(msg.position))

    def _on_camera_info(self, msg: CameraInfo):
        k = list(msg.k)
        if msg.width == 0 or not all(math.isfinite(v) for v in k) or k[0] <= 0:
            return
        centre = (k[2], k[5])
        if centre != self.params.centre or k[0] != self.plane.camera_matrix[0, 0]:
            self.plane = TablePlane(np.array(k, float).reshape(3, 3), self.plane_height)
            self.params = TrackerParams(centre, self.params.deadband_px, self.params.move_duration,
                                        self.params.max_step, self.params.min_step, self.params.lost_timeout)
            self.tracker.params = self.params

    def _on_target(self, msg: PointStamped):
        stamp = stamp_seconds(msg.header.stamp)
        neck = self.joints.at(stamp)
        if neck is None:
            self._warn('joints', 'target ignored: no /icub/joint_states yet, the neck pose is unknown')
            return
        try:
            decision = self.tracker.on_target(self._now(), stamp, msg.point.x, msg.point.y, neck)
        except TargetError as err:
            self._warn('nan', f'ignored a target on the target topic: {err}')
            return
        if decision.note:
            self.get_logger().info(decision.note)
        if decision.command is not None:
            command = JointState()
            command.header.stamp = self.get_clock().now().to_msg()
            command.name = [PITCH, YAW]
            command.position = [float(decision.command[PITCH]), float(decision.command[YAW])]
            self.command_pub.publish(command)

    def _on_tick(self):
        decision = self.tracker.tick(self._now())
        if decision.note:
            self.get_logger().info(decision.note)

    def _warn(self, key: str, text: str):
        now = self._now()
        if now - self._warned_at.get(key, -1e9) >= WARN_PERIOD_S:
            self._warned_at[key] = now
            self.get_logger().warning(text)

    def destroy_node(self):
        self.kinematics.close()
        return super().destroy_node()


def main(args=None):
    rclpy.init(args=args)
    node = HeadTrackerNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
