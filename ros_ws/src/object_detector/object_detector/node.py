"""object_detector: the paper's Object Detector as a ROS 2 node.

Subscribes to the head camera (and its camera_info) and to /icub/joint_states (for the eye
pose the frame was taken in); publishes the tool's 16 features, its pixel centroid and area
for the head tracker, and a segmented image. All recognition is in detector.py; this module
only wires topics, parameters and QoS to it.
"""
import json

import numpy as np
import rclpy
from geometry_msgs.msg import PointStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float32MultiArray, String

from icub_sim.camera import CameraIntrinsics
from icub_sim.lexicon import load_lexicon
from icub_sim.robot import NECK_JOINTS, TORSO_JOINTS
from icub_sim.world import TABLE_TOP_Z

from .calibrate import DEFAULT_MODEL_PATH
from .descriptors import NAMES
from .detector import DetectorParams, ObjectDetector, Status, segmented_image
from .eye_kinematics import EyeKinematics
from .image_conversion import ImageConversionError, fill_image, image_to_rgb
from .joint_history import JointHistory, stamp_seconds
from .segmentation import SegmentationParams
from .shape_model import ShapeModel

LATEST_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
WARN_PERIOD_S = 5.0


class ObjectDetectorNode(Node):
    def __init__(self):
        super().__init__('object_detector')
        declare = lambda name, default: self.declare_parameter(name, default).value  # noqa: E731
        topics = {key: declare(f'{key}_topic', default) for key, default in (
            ('image', '/icub/camera/image_raw'), ('camera_info', '/icub/camera/camera_info'),
            ('joint_states', '/icub/joint_states'), ('features', '/object_detector/features'),
            ('target', '/object_detector/target'), ('segmented', '/object_detector/segmented'),
            ('status', '/object_detector/status'))}
        seg = SegmentationParams()
        segmentation = SegmentationParams(**{
            name: int(declare(name, getattr(seg, name))) for name in seg.__dataclass_fields__})
        base = DetectorParams()
        params = DetectorParams(
            segmentation=segmentation,
            tool_top_height=declare('tool_top_height', base.tool_top_height),
            max_hue_distance=declare('max_hue_distance', base.max_hue_distance),
            max_shape_distance=declare('max_shape_distance', base.max_shape_distance))
        self.publish_segmented = declare('publish_segmented', True)
        lexicon = load_lexicon(declare('lexicon_path', '') or None)
        model_path = declare('shape_model', '') or str(DEFAULT_MODEL_PATH)
        shape_model = ShapeModel.load(model_path, lexicon.shapes, NAMES)
        self.intrinsics = CameraIntrinsics()
        self.detector = ObjectDetector(lexicon, shape_model, self.intrinsics.matrix(),
                                       declare('table_top_z', TABLE_TOP_Z), params)
        self.kinematics = EyeKinematics.load(declare('model', 'iCubGazeboV2_7'))
        self.joints = JointHistory(NECK_JOINTS + TORSO_JOINTS)
        self._last_status = None
        self._warned_at: dict[str, float] = {}

        self.features_pub = self.create_publisher(Float32MultiArray, topics['features'], LATEST_QOS)
        self.status_pub = self.create_publisher(String, topics['status'], LATEST_QOS)
        self.target_pub = self.create_publisher(PointStamped, topics['target'], qos_profile_sensor_data)
        self.segmented_pub = self.create_publisher(Image, topics['segmented'], qos_profile_sensor_data)
        self.create_subscription(Image, topics['image'], self._on_image, qos_profile_sensor_data)
        self.create_subscription(CameraInfo, topics['camera_info'], self._on_camera_info,
                                 qos_profile_sensor_data)
        self.create_subscription(JointState, topics['joint_states'], self._on_joint_state,
                                 qos_profile_sensor_data)
        self.get_logger().info(f'shape model {model_path} ({len(shape_model.labels)} views); '
                               f'watching {topics["image"]}')

    # --- inputs -------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState):
        self.joints.add(stamp_seconds(msg.header.stamp), list(msg.name), list(msg.position))

    def _on_camera_info(self, msg: CameraInfo):
        k = np.array(msg.k, float).reshape(3, 3)
        if msg.width == 0 or msg.height == 0 or not np.all(np.isfinite(k)) or k[0, 0] <= 0:
            self._warn('camera_info', f'ignoring camera_info {msg.width}x{msg.height} with K={list(msg.k)}')
            return
        if (msg.width, msg.height) != (self.intrinsics.width, self.intrinsics.height) or not np.allclose(
                k, self.intrinsics.matrix()):
            self.intrinsics = CameraIntrinsics(msg.width, msg.height, k[0, 0], k[1, 1], k[0, 2], k[1, 2])
            self.detector.set_camera_matrix(k)
            self.get_logger().info(f'camera model from camera_info: {msg.width}x{msg.height}, '
                                   f'fx={k[0, 0]:.2f} fy={k[1, 1]:.2f} cx={k[0, 2]:.1f} cy={k[1, 2]:.1f}')

    def _on_image(self, msg: Image):
        try:
            rgb = image_to_rgb(msg, (self.intrinsics.width, self.intrinsics.height))
        except ImageConversionError as err:
            self._warn(str(err), f'dropped a frame on the image topic: {err}')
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
            self.segmented_pub.publish(fill_image(Image(header=header), segmented_image(rgb, detection)))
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

    def _warn(self, key: str, text: str):
        # Once per WARN_PERIOD_S per kind: a stream of bad frames must not flood the log.
        now = self.get_clock().now().nanoseconds * 1e-9
        if now - self._warned_at.get(key, -1e9) >= WARN_PERIOD_S:
            self._warned_at[key] = now
            self.get_logger().warning(text)

    def destroy_node(self):
        self.kinematics.close()
        return super().destroy_node()


def main(args=None):
    rclpy.init(args=args)
    node = ObjectDetectorNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
