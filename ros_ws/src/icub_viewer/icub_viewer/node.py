"""icub_viewer: the robot's streams on one local web page, and a command box that talks back.

Subscribes to the camera and the detector's segmentation (while a tab is open), the
detector's target and status, the joint states, the arm and head commands,
/grounding/status and word_teacher's /grounding/teaching; serves the page on `host`:`port`
(127.0.0.1 unless the user names another address; port 0 picks a free one) and pushes
JPEG frames and JSON over a WebSocket. What a tab sends is checked (protocol.py) and
published on /grounding/command, /sim/object or /grounding/teach. Topic names are relative,
so namespaces and remapping (`--ros-args -r icub/joint_states:=...`) apply.
"""
from __future__ import annotations

import json
import os
import time
from collections import Counter

import cv2
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import String

from icub_ros import params, paths, qos, topics
from icub_ros.images import ImageConversionError, image_to_rgb
from icub_ros.node_main import StartupError, main_for
from icub_ros.stamps import stamp_seconds
from icub_ros.throttle import ThrottledWarnings
from icub_sim.lexicon import LexiconError, load_lexicon

from .protocol import TEACH_KINDS, Request
from .server import ServerStartError, ViewerServer
from .views import (
    ARM_JOINTS,
    HEAD_JOINTS,
    JointSampler,
    LessonView,
    PictureOverlays,
    RateGate,
    StatusLog,
    blob_outline,
    detector_view,
    load_trained,
    trajectory_view,
)

CAMERA, SEGMENTED = b'\x00', b'\x01'  # first byte of a binary frame: which picture it is
LOOPBACK = ('127.0.0.1', 'localhost', '::1')
TAB_GRACE_S = 5.0


class ViewerNode(Node):
    def __init__(self):
        super().__init__('icub_viewer')
        declare = lambda name, default, text, **limits: params.declare(self, name, default, text, **limits)  # noqa: E731
        host = declare('host', '127.0.0.1', 'address the page is served on; loopback unless you name '
                       'another (anyone who reaches it can command the robot)')
        port = declare('port', 8080, 'TCP port of the page; 0 picks a free one (the URL is logged)',
                       minimum=0, maximum=65535)
        # A monitor yields to the control loop: on a machine with few cores, the bridge's joint
        # states and the network's steps come first (docs/viewer.md gives the measured cost).
        niceness = declare('niceness', 10, 'added to this process\'s CPU niceness at start (0: none)',
                           minimum=0, maximum=19)
        if niceness:
            os.nice(niceness)
        window_s = declare('window_s', 10.0, 'seconds of joint history in the plots', minimum=0.5, maximum=600.0)
        plot_rate = declare('plot_rate', 20.0, 'joint samples per second sent to the page',
                            minimum=1.0, maximum=200.0)
        self.jpeg_quality = declare('jpeg_quality', 80, 'JPEG quality of the pushed frames',
                                    minimum=1, maximum=100)
        # On a 2-core machine the tab's decoding and drawing compete with the control loop
        # (docs/viewer.md): the page gets fewer camera frames than the camera makes, enough
        # to see motion, and a frame skipped here is neither converted nor encoded.
        camera_rate = declare('camera_rate', 8.0, 'camera pictures (and blob outlines) per second sent '
                              'to the page at most', minimum=0.1, maximum=100.0)
        self.camera_gate = RateGate(camera_rate)
        # Each picture goes out with the outline and target of its own frame (views.py).
        self.overlays = PictureOverlays()
        # The segmentation picture is a second view of what the camera picture already shows
        # outlined: pushed a few times a second, it costs the page and this node a third as much.
        self.segmented_gate = RateGate(declare('segmented_rate', 4.0, 'segmentation pictures per second '
                                               'sent to the page', minimum=0.1, maximum=100.0))
        dataset = declare('dataset', str(paths.share_file('grounding_net', paths.DATASET)),
                          'data set with the trained trajectories drawn after a command')
        lexicon_path = declare('lexicon_path', '', "lexicon whose tools the picker offers ('': the default)")
        self.trained = self._trained(dataset)
        self.joints = JointSampler(plot_rate, window_s)
        self.statuses = StatusLog()
        self.lesson = LessonView()
        self.heard = Counter()  # messages per stream since the last rates report
        self._warn = ThrottledWarnings(self.get_logger()).warn

        self.command_pub = self.create_publisher(String, 'grounding/command', qos.COMMAND)
        self.object_pub = self.create_publisher(String, 'sim/object', qos.COMMAND)
        # word_teacher reads its requests keep-all, as the network reads commands.
        self.teach_pub = self.create_publisher(String, topics.TEACH, qos.COMMAND_QUEUE)
        self.publishers_by_kind = {'command': self.command_pub, 'tool': self.object_pub,
                                   **{kind: self.teach_pub for kind in TEACH_KINDS}}
        try:
            tools = load_lexicon(lexicon_path or None).object_words
        except LexiconError as err:
            raise StartupError(str(err)) from None
        self.server = ViewerServer(
            host, port, tools, self.on_request, window_rows=self.joints.window.maxlen,
            hello={'tools': list(tools), 'arm_joints': list(ARM_JOINTS), 'head_joints': list(HEAD_JOINTS),
                   'window_s': window_s},
            log=self.get_logger().info, warn=lambda line: self._warn('tab', line))
        url = self.server.start()

        sensor, command = qos.SENSOR_SUBSCRIBER, qos.COMMAND
        # The pictures (230 kB a frame) are subscribed to only while a tab is open: with none,
        # the camera is not copied to this process and the detector draws no segmentation.
        self.picture_subscriptions = []
        self.no_tab_since: float | None = None
        self.create_timer(0.25, self.follow_tabs)
        self.create_subscription(PointStamped, 'object_detector/target', self.on_target, sensor)
        self.create_subscription(String, 'object_detector/status', self.on_detector_status, qos.LATEST)
        self.create_subscription(JointState, 'icub/joint_states', self.on_joint_states, sensor)
        self.create_subscription(JointState, 'icub/right_arm/command', self.on_command_sent, command)
        self.create_subscription(JointState, 'icub/head/command', self.on_command_sent, command)
        self.create_subscription(String, 'grounding/status', self.on_status, qos.STATUS)
        self.create_subscription(String, topics.TEACHING, self.on_teaching, qos.STATUS)
        self.rates_period = 2.0
        self.create_timer(self.rates_period, self.report_rates)
        if host not in LOOPBACK:
            self.get_logger().warning(f'serving on {host}: anyone who can reach it can command the robot')
        self.get_logger().info(f'viewer at {url}')

    def _trained(self, path: str) -> dict:
        try:
            return load_trained(path)
        except (OSError, ValueError, KeyError) as err:
            # The page still works without it: it then draws the executed trajectory alone.
            self.get_logger().error(f'no trained trajectories from {path}: {err}')
            return {}

    def follow_tabs(self) -> None:
        now = time.monotonic()
        self._release_overdue(now)  # the camera may have stopped
        if self.server.clients:
            self.no_tab_since = None
            if not self.picture_subscriptions:
                sensor = qos.SENSOR_SUBSCRIBER
                self.picture_subscriptions = [
                    self.create_subscription(Image, 'icub/camera/image_raw', self.on_camera, sensor),
                    self.create_subscription(Image, 'object_detector/segmented', self.on_segmented, sensor)]
                self.get_logger().info('a tab is open: subscribed to the camera and the segmentation')
        elif self.picture_subscriptions:
            # A grace period: a reloaded page must not make the pictures come and go.
            self.no_tab_since = self.no_tab_since or now
            if now - self.no_tab_since > TAB_GRACE_S:
                for subscription in self.picture_subscriptions:
                    self.destroy_subscription(subscription)
                self.picture_subscriptions = []
                self.get_logger().info('no tab open: unsubscribed from the pictures')

    def report_rates(self) -> None:
        # What the node hears, so a tab can tell a slow stream from a slow page.
        self.server.offer_json('rates', {'type': 'rates', **{
            name: round(count / self.rates_period, 1) for name, count in self.heard.items()}})
        self.heard.clear()

    # --- pictures: heard and encoded only while a tab is open ----------------------------
    def on_camera(self, msg: Image) -> None:
        self.heard['camera_hz'] += 1
        now = time.monotonic()
        if self.server.clients and self.camera_gate.due(now):
            rgb = self._rgb(msg, 'camera')
            if rgb is not None:
                self.overlays.hold(stamp_seconds(msg.header.stamp), CAMERA + self._jpeg(rgb), now)
        self._release_overdue(now)

    def on_segmented(self, msg: Image) -> None:
        self.heard['segmented_hz'] += 1
        stamp = stamp_seconds(msg.header.stamp)
        picture, overlay = self.segmented_gate.due(time.monotonic()), self.overlays.wanted(stamp)
        if self.server.clients and (picture or overlay):
            rgb = self._rgb(msg, 'segmented')
            if rgb is None:
                return
            if picture:
                self.server.offer('segmented', SEGMENTED + self._jpeg(rgb))
            if overlay:
                outline = {'points': blob_outline(rgb), 'width': int(msg.width), 'height': int(msg.height)}
                self._send_picture(*self.overlays.segmented(stamp, outline))

    def on_target(self, msg: PointStamped) -> None:
        self.overlays.target(stamp_seconds(msg.header.stamp), {
            'x': round(msg.point.x, 1), 'y': round(msg.point.y, 1), 'area_px': round(msg.point.z)})

    def _release_overdue(self, now: float) -> None:
        for picture, overlay in self.overlays.expired(now):
            self._send_picture(picture, overlay)

    def _send_picture(self, picture: bytes, overlay: dict) -> None:
        # In one hand-over, so a tab takes the two together (the overlay first).
        self.server.offer_together(('overlay', overlay), ('camera', picture))

    def _rgb(self, msg: Image, what: str):
        try:
            return image_to_rgb(msg)
        except ImageConversionError as err:
            self._warn(what, f'dropped a {what} frame: {err}')
            return None

    def _jpeg(self, rgb) -> bytes:
        ok, jpeg = cv2.imencode('.jpg', cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                                [cv2.IMWRITE_JPEG_QUALITY, int(self.jpeg_quality)])
        return jpeg.tobytes() if ok else b''

    # --- words and joints ----------------------------------------------------------------
    def on_detector_status(self, msg: String) -> None:
        summary = self._json(msg, 'object_detector/status')
        if summary is not None:
            self.server.offer_json('detector', detector_view(summary))

    def on_status(self, msg: String) -> None:
        status = self._json(msg, 'grounding/status')
        if status is None:
            return
        self.statuses.add(status)
        self.server.offer_json('status', self.statuses.view())
        trajectory = trajectory_view(status, self.trained)
        if trajectory is not None:
            self.server.offer_json('trajectory', trajectory)

    def on_teaching(self, msg: String) -> None:
        status = self._json(msg, topics.TEACHING)
        if status is not None:
            self.server.offer_json('lesson', self.lesson.view(status))

    def on_joint_states(self, msg: JointState) -> None:
        self.heard['joint_states_hz'] += 1
        row = self.joints.measure(stamp_seconds(msg.header.stamp), msg.name, msg.position)
        if row is not None:
            self.server.offer_row(row)

    def on_command_sent(self, msg: JointState) -> None:
        self.joints.command(msg.name, msg.position)

    def _json(self, msg: String, topic: str):
        try:
            value = json.loads(msg.data)
        except json.JSONDecodeError as err:
            self._warn(topic, f'ignoring a message on {topic} that is not JSON: {err}')
            return None
        return value if isinstance(value, dict) else None

    # --- requests from a tab (the server's thread; rclpy publishers are thread-safe) ----
    def on_request(self, request: Request) -> None:
        self.publishers_by_kind[request.kind].publish(String(data=request.text))
        self.get_logger().info(f'tab: {request.kind} {request.text!r}')

    def destroy_node(self):
        self.server.stop()
        return super().destroy_node()


def start_viewer() -> ViewerNode:
    try:
        return ViewerNode()
    except ServerStartError as err:
        raise StartupError(str(err)) from None


# The EventsExecutor (C++) serves the viewer's ~150 callbacks a second for a third of the
# CPU the SingleThreadedExecutor took (5.5% against 15.3% of a core with a tab open,
# docs/viewer.md); every core it leaves is the graph's.
main = main_for(start_viewer, 'icub_viewer', executor='events')
