"""head_tracker: the paper's Head Tracker as a ROS 2 node.

Follows /object_detector/target (pixel centroid) with the neck: gaze shifts on
/icub/head/command (neck_pitch, neck_yaw by name) decided by control.HeadTracker, their goal
angles from gaze.solve_gaze with the iCub's URDF kinematics. The neck angles each frame was
taken with come from /icub/joint_states (by the target's stamp). Wiring only.
"""

from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, JointState

from icub_ros import qos
from icub_ros.images import ImageConversionError, intrinsics_from_camera_info
from icub_ros.node_main import main_for
from icub_ros.params import declare
from icub_ros.stamps import stamp_seconds
from icub_ros.throttle import ThrottledWarnings
from icub_sim.camera import CameraIntrinsics
from icub_sim.robot import DEFAULT_MODEL, NECK_JOINTS, TORSO_JOINTS
from icub_sim.world import TABLE_TOP_Z
from perception_geometry.eye_kinematics import EyeKinematics
from perception_geometry.joint_history import JointHistory
from perception_geometry.table_geometry import TOOL_TOP_HEIGHT, TablePlane

from .control import HeadTracker, TargetError, TrackerParams
from .gaze import PITCH, YAW, solve_gaze

TICK_PERIOD_S = 0.05  # the tracker notices a lost target within this


class HeadTrackerNode(Node):
    def __init__(self):
        super().__init__('head_tracker')
        param = lambda name, default, text, **kw: declare(self, name, default, text, **kw)  # noqa: E731
        base = TrackerParams()
        intrinsics = CameraIntrinsics()
        self.params = TrackerParams(
            centre=(intrinsics.cx, intrinsics.cy),
            deadband_px=param('deadband_px', base.deadband_px,
                              'px: the target within this of the image centre needs no gaze shift', minimum=0.0),
            move_duration=param('move_duration', base.move_duration,
                                's: the time the neck is given for one gaze shift', minimum=0.0),
            max_step=param('max_step', base.max_step, 'rad: largest gaze shift per joint', minimum=0.0),
            min_step=param('min_step', base.min_step, 'rad: smaller shifts are not sent', minimum=0.0),
            lost_timeout=param('lost_timeout', base.lost_timeout,
                               's without a target before it counts as lost', minimum=0.0))
        self.plane_height = (param('table_top_z', TABLE_TOP_Z, 'm: height of the table top in the robot root frame')
                             + param('tool_top_height', TOOL_TOP_HEIGHT,
                                     'm: height above the table of the plane tools are measured on', minimum=0.0))
        self.kinematics = EyeKinematics.load(param('model', DEFAULT_MODEL,
                                                   'icub-models robot whose head kinematics are used'))
        limits = {j: self.kinematics.robot.limits(j) for j in (PITCH, YAW)}
        self.plane = TablePlane(intrinsics.matrix(), self.plane_height)
        self.tracker = HeadTracker(self._solve, limits, self.params)
        self.joints = JointHistory(NECK_JOINTS + TORSO_JOINTS)
        self._warn = ThrottledWarnings(self.get_logger()).warn

        self.command_pub = self.create_publisher(JointState, 'icub/head/command', qos.COMMAND)
        self.create_subscription(PointStamped, 'object_detector/target', self._on_target, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(JointState, 'icub/joint_states', self._on_joint_state, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(CameraInfo, 'icub/camera/camera_info', self._on_camera_info,
                                 qos.SENSOR_SUBSCRIBER)
        self.create_timer(TICK_PERIOD_S, self._on_tick)
        self.get_logger().info(f'tracking {self.resolve_topic_name("object_detector/target")} with gaze shifts '
                               f'of {self.params.move_duration:g} s on {self.resolve_topic_name("icub/head/command")}')

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _solve(self, neck, pixel, centre):
        return solve_gaze(self.kinematics.eye_pose, self.plane, neck, pixel, centre)

    def _on_joint_state(self, msg: JointState):
        names, positions = list(msg.name), list(msg.position)
        problem = self.joints.refusal(names, positions)
        if problem is not None:
            self._warn(f'joint_states {problem[-12:]}',
                       f'ignoring a joint state on {self.resolve_topic_name("icub/joint_states")}: {problem}')
            return
        self.joints.add(stamp_seconds(msg.header.stamp), names, positions)

    def _on_camera_info(self, msg: CameraInfo):
        try:
            seen = intrinsics_from_camera_info(msg)
        except ImageConversionError as err:
            self._warn(f'camera_info {str(err)[:24]}',  # one per kind of problem
                       f'ignoring {self.resolve_topic_name("icub/camera/camera_info")}: {err}')
            return
        centre = (seen.cx, seen.cy)
        if centre != self.params.centre or seen.fx != self.plane.camera_matrix[0, 0]:
            self.plane = TablePlane(seen.matrix(), self.plane_height)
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
            self._warn('nan', f'ignored a target on {self.resolve_topic_name("object_detector/target")}: {err}')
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


    def destroy_node(self):
        self.kinematics.close()
        return super().destroy_node()


main = main_for(HeadTrackerNode, 'head_tracker')
