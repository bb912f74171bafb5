"""icub_real_adapter: the graph's robot topics on a real iCub, through yarp-devices-ros2.

It stands where icub_bridge stands in simulation (scripts/run_graph.sh --robot real). At start
it waits for the driver's services, checks that every joint the graph commands is in
get_joints_names, and sets and confirms the control mode; any failure is one fatal line. Then
it republishes the driver's joint states and camera under the graph's names, stamped on
arrival (the driver's frame grabber stamps every image 0; the driver's own stamps go out on
.../time_reference), and turns the graph's arm and head commands into the driver's Position or
PositionDirect messages once the rule of adapter.py has passed them.
"""
import re
import time

import rclpy
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState, TimeReference
from std_msgs.msg import Header, String
from yarp_control_msgs.msg import Position, PositionDirect
from yarp_control_msgs.srv import GetControlModes, GetJointsNames, SetControlModes

from icub_ros import qos
from icub_ros.node_main import StartupError, main_for
from icub_ros.params import declare
from icub_sim.joint_commands import RobotCommandError, urdf_limits
from icub_sim.robot import DEFAULT_MODEL

from .adapter import (
    COMMANDED,
    DIRECT_TOPIC,
    PLACEMENT_REFUSAL,
    POSITION_TOPIC,
    AdapterConfig,
    AdapterError,
    Commands,
    check_driver_joints,
    check_modes,
    check_reply,
)

REFUSAL_PERIOD_S = 5.0


class ICubRealAdapter(Node):
    def __init__(self):
        super().__init__('icub_real_adapter')
        param = lambda name, default, text, **kw: declare(self, name, default, text, **kw)  # noqa: E731
        prefix = param('driver_prefix', '/icub/control', "the driver's msgs_name: its command topics and services")
        states = param('driver_joint_states', '/icub/joint_states_raw', "the driver's topic_name (JointState)")
        image = param('driver_image', '/icub/cam/right/image', "the frame grabber's topic_name (Image)")
        info = param('driver_camera_info', '/icub/cam/right/camera_info', "the frame grabber's CameraInfo")
        self.wait_s = param('driver_timeout', 30.0, 's: how long start-up waits for each driver service',
                            minimum=0.1)
        config = AdapterConfig(
            mode=param('mode', 'POSITION', 'POSITION (moves at a speed) or POSITION_DIRECT (set-points)'),
            move_time=param('move_time', 0.2, 's: a POSITION move takes this long', minimum=0.01),
            min_speed=param('min_speed', 0.02, 'rad/s: the slowest ref speed sent', minimum=1e-6),
            max_speed=param('max_speed', 1.0, 'rad/s: the fastest ref speed sent', minimum=1e-6),
            max_step=param('max_step', 0.05, 'rad: POSITION_DIRECT set-points stay this close to the '
                           'measured joint', minimum=0.0, maximum=0.5),
            torso=tuple(param('torso_positions', [0.0, 0.0, 0.0], 'rad: torso pitch, roll, yaw published '
                              'when the driver has no torso joints')))
        model = param('model', DEFAULT_MODEL, 'icub-models robot whose URDF limits every command is held to')
        try:
            config.check()
            limits = urdf_limits(model, COMMANDED)
            offered = self._start_driver(prefix, config.mode)
            self.commands = Commands(config, limits, offered)
        except (AdapterError, KeyError, FileNotFoundError) as err:
            raise StartupError(err.args[0] if isinstance(err, KeyError) else str(err)) from err
        self._refused_at: dict = {}

        self.joint_pub = self.create_publisher(JointState, 'icub/joint_states', qos.JOINT_STATE_PUBLISHER)
        self.joint_ref_pub = self.create_publisher(TimeReference, 'icub/joint_states/time_reference',
                                                   qos.SENSOR_PUBLISHER)
        self.image_pub = self.create_publisher(Image, 'icub/camera/image_raw', qos.SENSOR_PUBLISHER)
        self.info_pub = self.create_publisher(CameraInfo, 'icub/camera/camera_info', qos.SENSOR_PUBLISHER)
        self.image_ref_pub = self.create_publisher(TimeReference, 'icub/camera/time_reference', qos.SENSOR_PUBLISHER)
        self.position_pub = self.create_publisher(Position, f'{prefix}/{POSITION_TOPIC}', qos.COMMAND)
        self.direct_pub = self.create_publisher(PositionDirect, f'{prefix}/{DIRECT_TOPIC}', qos.COMMAND)
        self.create_subscription(JointState, states, self._on_driver_state, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(Image, image, self._on_driver_image, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(CameraInfo, info, self._on_driver_info, qos.SENSOR_SUBSCRIBER)
        for topic, group in (('icub/right_arm/command', 'right arm'), ('icub/head/command', 'head')):
            self.create_subscription(JointState, topic, self._command_handler(topic, group), qos.COMMAND)
        for topic in ('sim/object', 'icub/right_hand/grasp'):
            self.create_subscription(String, topic, self._refusal_handler(topic), qos.COMMAND)
        assumed = ', the torso assumed still' if self.commands.torso_assumed else ''
        self.get_logger().info(f'driving the real iCub at {prefix} in {config.mode}{assumed}')

    # --- start-up: the driver's services ------------------------------------------------
    def _call(self, service_type, name, request):
        # Spun here, in the constructor: the node joins its executor only once it has started.
        client = self.create_client(service_type, name)
        if not client.wait_for_service(timeout_sec=self.wait_s):
            raise AdapterError(f'no driver service {name} after {self.wait_s:g} s (is the robot\'s '
                               'controlBoard_nws_ros2 up with this msgs_name, on this ROS_DOMAIN_ID?)')
        future = client.call_async(request)
        rclpy.spin_until_future_complete(self, future, timeout_sec=self.wait_s)
        if not future.done() or future.result() is None:
            raise AdapterError(f'driver service {name} did not answer in {self.wait_s:g} s')
        return future.result()

    def _start_driver(self, prefix: str, mode: str) -> list[str]:
        reply = self._call(GetJointsNames, f'{prefix}/get_joints_names', GetJointsNames.Request())
        check_reply('get_joints_names', reply.response, reply.opt_descr)
        offered = list(reply.names)
        check_driver_joints(offered)
        names = list(COMMANDED)
        reply = self._call(SetControlModes, f'{prefix}/set_modes',
                           SetControlModes.Request(names=names, modes=[mode] * len(names)))
        check_reply(f'set_modes {mode}', reply.response, reply.opt_descr)
        modes = self._call(GetControlModes, f'{prefix}/get_modes', GetControlModes.Request(names=names))
        check_reply('get_modes', modes.response, modes.opt_descr)
        check_modes(names, list(modes.modes), mode)
        return offered

    # --- the driver's streams -----------------------------------------------------------
    def _time_reference(self, stamp, driver_stamp, source):
        return TimeReference(header=Header(stamp=stamp), time_ref=driver_stamp, source=source)

    def _on_driver_state(self, msg: JointState):
        state = self.commands.joint_state(list(msg.name), list(msg.position), list(msg.velocity))
        if state is None:
            self._refuse('joint states', 'short', 'a driver joint state without every joint the graph '
                         'needs (or with mismatched lengths) was not republished')
            return
        out = JointState(name=list(state[0]), position=list(state[1]), velocity=list(state[2]))
        out.header.stamp = self.get_clock().now().to_msg()   # on arrival: the graph's clock
        out.header.frame_id = msg.header.frame_id
        self.joint_pub.publish(out)
        self.joint_ref_pub.publish(self._time_reference(out.header.stamp, msg.header.stamp, 'controlBoard_nws_ros2'))

    def _on_driver_image(self, msg: Image):
        driver_stamp = msg.header.stamp
        msg.header.stamp = self.get_clock().now().to_msg()   # the frame grabber leaves it 0
        self.image_pub.publish(msg)
        self.image_ref_pub.publish(self._time_reference(msg.header.stamp, driver_stamp, 'frameGrabber_nws_ros2'))

    def _on_driver_info(self, msg: CameraInfo):
        msg.header.stamp = self.get_clock().now().to_msg()
        self.info_pub.publish(msg)

    # --- the graph's commands -----------------------------------------------------------
    def _command_handler(self, topic, group):
        def on_command(msg: JointState):
            try:
                command = self.commands.command(group, list(msg.name), list(msg.position))
            except (RobotCommandError, ValueError) as err:
                self._refuse(topic, err, f'rejected {topic}: {err}; nothing sent to the robot')
                return
            for warning in command.warnings:
                self.get_logger().warning(f'{topic}: {warning}')
            if command.direct:
                self.direct_pub.publish(PositionDirect(names=list(command.names), positions=list(command.positions)))
            else:
                self.position_pub.publish(Position(names=list(command.names), positions=list(command.positions),
                                                   ref_velocities=list(command.ref_velocities)))
        return on_command

    def _refusal_handler(self, topic):
        def on_message(msg: String):
            self._refuse(topic, 'refused', f'refused {topic} {msg.data[:80]!r}: {PLACEMENT_REFUSAL}'
                         if topic == 'sim/object' else f'refused {topic} {msg.data[:80]!r}: the real hand '
                         'is not driven by this graph')
        return on_message

    def _refuse(self, topic, err, text):
        # Once per REFUSAL_PERIOD_S per topic and kind of problem, as the bridge does.
        key = (topic, re.sub(r'[\d.]+', '#', str(err))[:40])
        now = time.monotonic()
        if now - self._refused_at.get(key, -1e9) >= REFUSAL_PERIOD_S:
            self._refused_at[key] = now
            self.get_logger().error(text if len(text) <= 400 else f'{text[:400]}... ({len(text)} characters)')


# On the control path, as the bridge is: joint states in, set-points out (icub_ros.realtime).
main = main_for(ICubRealAdapter, 'icub_real_adapter', realtime_path=True)
