"""object_detector: the paper's Object Detector as a ROS 2 node.

Subscribes to the head camera (and its camera_info) and to /icub/joint_states (for the eye
pose the frame was taken in); publishes the tool's 16 features, its pixel centroid and area
for the head tracker, and a segmented image. All recognition is in detector.py; this module
only wires topics, parameters and QoS to it.
"""
import json

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float32MultiArray, String

from icub_ros import paths, qos
from icub_ros.images import ImageConversionError, image_msg, image_to_rgb, intrinsics_from_camera_info
from icub_ros.node_main import StartupError, main_for
from icub_ros.params import declare
from icub_ros.stamps import stamp_seconds
from icub_ros.throttle import ThrottledWarnings
from icub_sim.camera import CameraIntrinsics
from icub_sim.lexicon import LexiconError, load_lexicon
from icub_sim.robot import DEFAULT_MODEL, NECK_JOINTS, TORSO_JOINTS
from icub_sim.world import TABLE_TOP_Z
from perception_geometry.eye_kinematics import EyeKinematics
from perception_geometry.joint_history import JointHistory

from .descriptors import NAMES
from .detector import DetectorParams, ObjectDetector, Status, segmented_image
from .segmentation import SegmentationParams
from .shape_model import ShapeModel, ShapeModelError


class ObjectDetectorNode(Node):
    def __init__(self):
        super().__init__('object_detector')
        param = lambda name, default, text, **kw: declare(self, name, default, text, **kw)  # noqa: E731
        seg = SegmentationParams()
        segmentation = SegmentationParams(**{
            name: param(name, getattr(seg, name), f'segmentation: {name} (see segmentation.py)', minimum=0)
            for name in seg.__dataclass_fields__})
        base = DetectorParams()
        params = DetectorParams(
            segmentation=segmentation,
            tool_top_height=param('tool_top_height', base.tool_top_height,
                                  'm: height above the table of the plane tools are measured on', minimum=0.0),
            max_hue_distance=param('max_hue_distance', base.max_hue_distance,
                                   'largest hue distance (0..256) to a lexicon colour', minimum=0.0),
            max_shape_distance=param('max_shape_distance', base.max_shape_distance,
                                     'largest scaled descriptor distance to a shape prototype', minimum=0.0))
        self.publish_segmented = param('publish_segmented', True,
                                       'publish object_detector/segmented when someone subscribes')
        lexicon_path = param('lexicon_path', '', 'lexicon JSON file; empty: the installed data/lexicon.json')
        model_path = param('shape_model', '', 'shape model JSON; empty: the installed one') or str(
            paths.share_file('object_detector', paths.SHAPE_MODEL))
        table_top_z = param('table_top_z', TABLE_TOP_Z, 'm: height of the table top in the robot root frame')
        robot_model = param('model', DEFAULT_MODEL, 'icub-models robot whose head kinematics are used')
        try:
            lexicon = load_lexicon(lexicon_path or paths.share_file('object_detector', paths.LEXICON))
            shape_model = ShapeModel.load(model_path, lexicon.shapes, NAMES)
        except (LexiconError, ShapeModelError) as err:
            raise StartupError(str(err)) from err
        self.intrinsics = CameraIntrinsics()
        self.detector = ObjectDetector(lexicon, shape_model, self.intrinsics.matrix(), table_top_z, params)
        self.kinematics = EyeKinematics.load(robot_model)
        self.joints = JointHistory(NECK_JOINTS + TORSO_JOINTS)
        self._last_status = None
        self._warn = ThrottledWarnings(self.get_logger()).warn

        self.features_pub = self.create_publisher(Float32MultiArray, 'object_detector/features', qos.LATEST)
        self.status_pub = self.create_publisher(String, 'object_detector/status', qos.LATEST)
        self.target_pub = self.create_publisher(PointStamped, 'object_detector/target', qos.SENSOR_PUBLISHER)
        self.segmented_pub = self.create_publisher(Image, 'object_detector/segmented', qos.SENSOR_PUBLISHER)
        self.create_subscription(Image, 'icub/camera/image_raw', self._on_image, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(CameraInfo, 'icub/camera/camera_info', self._on_camera_info,
                                 qos.SENSOR_SUBSCRIBER)
        self.create_subscription(JointState, 'icub/joint_states', self._on_joint_state, qos.SENSOR_SUBSCRIBER)
        self.get_logger().info(f'shape model {model_path} ({len(shape_model.labels)} views); '
                               f'watching {self.resolve_topic_name("icub/camera/image_raw")}')

    # --- inputs -------------------------------------------------------------------------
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
        k = seen.matrix()
        if (seen.width, seen.height) != (self.intrinsics.width, self.intrinsics.height) or not np.allclose(
                k, self.intrinsics.matrix()):
            self.intrinsics = CameraIntrinsics(seen.width, seen.height, seen.fx, seen.fy, seen.cx, seen.cy)
            self.detector.set_camera_matrix(k)
            self.get_logger().info(f'camera model from camera_info: {msg.width}x{msg.height}, '
                                   f'fx={k[0, 0]:.2f} fy={k[1, 1]:.2f} cx={k[0, 2]:.1f} cy={k[1, 2]:.1f}')

    def _on_image(self, msg: Image):
        try:
            rgb = image_to_rgb(msg, (self.intrinsics.width, self.intrinsics.height))
        except ImageConversionError as err:
            topic = self.resolve_topic_name('icub/camera/image_raw')
            self._warn(str(err)[:40], f'dropped a frame on {topic}: {err}')
            return
        joints = self.joints.at(stamp_seconds(msg.header.stamp))
        if joints is None:
            self._warn('joints', 'no joint states yet: assuming the neck at zero for the eye pose')
            joints = {}
        detection = self.detector.detect(rgb, self.kinematics.eye_pose(
            {name: joints.get(name, 0.0) for name in self.joints.names}))
        self._publish(msg.header, rgb, detection)

    # --- outputs ------------------------------------------------------------------------
    def _publish(self, header, rgb, detection):
        if detection.blob is not None:
            target = PointStamped(header=header)
            target.point.x, target.point.y = detection.blob.centroid
            target.point.z = float(detection.blob.area_px)
            self.target_pub.publish(target)
        if detection.status is Status.TOOL:
            self.features_pub.publish(Float32MultiArray(data=[float(v) for v in detection.features]))
        elif detection.status is Status.NO_TOOL:
            self.features_pub.publish(Float32MultiArray())  # empty: no tool in view
        # Otherwise (cut by the border, touched by the arm, unsure) the last word stands.
        if self.publish_segmented and self.segmented_pub.get_subscription_count() > 0:
            segmented = image_msg(segmented_image(rgb, detection), header.stamp, header.frame_id)
            self.segmented_pub.publish(segmented)
        self._report(detection)

    def _report(self, detection):
        key = (detection.status, detection.colour, detection.big, detection.shape)
        if key == self._last_status:
            return
        self._last_status = key
        summary = detection.summary()
        self.status_pub.publish(String(data=json.dumps(summary)))
        if detection.status is Status.TOOL:
            size = 'big' if detection.big else 'small'
            self.get_logger().info(f'sees a {size} {detection.colour} {detection.shape} '
                                   f'({detection.area_cm2:.0f} cm2 on the table)')
        else:
            self.get_logger().info(f'{detection.status.value}: {detection.reason}')


    def destroy_node(self):
        self.kinematics.close()
        return super().destroy_node()


main = main_for(ObjectDetectorNode, 'object_detector')
