"""fake_controlboard_nws: a STAND-IN for the real iCub's yarp-devices-ros2 driver, for tests only.

It plays controlBoard_nws_ros2 (with msgs_name set) and frameGrabber_nws_ros2 over the PyBullet
iCub, so that icub_real_adapter can be tested here, where the real driver cannot run. It keeps
the published contract, including what a client must survive:
  - JointState on `joint_states`, stamped with the board's own clock (its physics time);
  - `<prefix>/position`, `/position_direct`, `/velocity` and the six services, with the
    driver's answers (OK, NAMES_ERROR, SIZE_ERROR, INVALID) and modes;
  - a message naming any unknown joint, or with lengths that do not match, is dropped silently;
  - a command acts only on joints in its mode: position-direct does nothing before set_modes;
  - nothing checks NaN or limits (PyBullet's clamp aside), as on the robot;
  - Image and CameraInfo stamped 0.
Every command it acts on is appended to `motor_log` (JSON lines), what the tests read as "what
reached a motor". The tool on the table is placed once at start (`tool`), as a lab sets it.
Run: python tests/real_robot/fake_controlboard_nws.py --ros-args -p tool:=KNIFE
"""
from __future__ import annotations

import json
import time

from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from yarp_control_msgs.msg import Position, PositionDirect, Velocity
from yarp_control_msgs.srv import (
    GetAvailableControlModes,
    GetControlModes,
    GetJointsNames,
    GetPosition,
    GetVelocity,
    SetControlModes,
)

from icub_bridge.simulation import BridgeConfig, BridgeCore, Pacer, home_arm_positions
from icub_ros import paths
from icub_ros.images import camera_info_msg, image_msg
from icub_ros.node_main import main_for
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS, TORSO_JOINTS

# A remapper of head 0-2, right arm 0-6 and torso 0-2: not the bridge's order, on purpose.
JOINTS = NECK_JOINTS + ARM_JOINTS + TORSO_JOINTS
SETTABLE = ('IDLE', 'POSITION', 'POSITION_DIRECT', 'VELOCITY')
TICK_S = 0.01         # s: physics, the joint state when due, the camera
DEFAULT_SPEED = 0.5   # rad/s: a Position without ref_velocities moves at the speed last set
ZERO = Time()


class FakeBoard:
    """The driver's message and mode rules, with no ROS: each returns the targets to apply."""

    def __init__(self, names):
        self.names = tuple(names)
        self.modes = {n: 'POSITION' for n in self.names}
        self.speeds = {n: DEFAULT_SPEED for n in self.names}

    def selected(self, names, values, extra=()):
        """{name: (value, extra)} or None, the driver's vector checks."""
        names = list(names) or list(self.names)
        if any(n not in self.modes for n in names) or len(values) != len(names) or (extra and len(extra) != len(names)):
            return None
        return {n: (v, extra[i] if extra else None) for i, (n, v) in enumerate(zip(names, values))}

    def position(self, msg) -> dict | None:
        chosen = self.selected(msg.names, msg.positions, msg.ref_velocities)
        if chosen is None:
            return None
        for n, (_, speed) in chosen.items():
            if speed is not None:
                self.speeds[n] = speed
        return {n: v for n, (v, _) in chosen.items() if self.modes[n] == 'POSITION'}

    def position_direct(self, msg) -> dict | None:
        chosen = self.selected(msg.names, msg.positions)
        return None if chosen is None else {n: v for n, (v, _) in chosen.items() if self.modes[n] == 'POSITION_DIRECT'}

    def set_modes(self, names, modes) -> str:
        names = list(names) or list(self.names)
        if any(n not in self.modes for n in names):
            return 'NAMES_ERROR'
        if len(modes) != len(names):
            return 'SIZE_ERROR'
        if any(m not in SETTABLE for m in modes):
            return 'INVALID'
        self.modes.update(zip(names, modes))
        return 'OK'


class FakeControlBoardNws(Node):
    def __init__(self):
        super().__init__('fake_controlboard_nws')
        param = lambda name, default: self.declare_parameter(name, default).value  # noqa: E731
        prefix = param('msgs_name', '/icub/control')
        self.motor_log = param('motor_log', '')
        home, _ = home_arm_positions(paths.share_file('icub_bridge', paths.DATASET))
        lexicon = str(paths.share_file('icub_bridge', paths.LEXICON))
        self.core = BridgeCore.create(BridgeConfig(lexicon_path=lexicon, start_arm=tuple(home),
                                                   camera_period=1.0 / param('camera_rate', 15.0)))
        tool = param('tool', '')
        if tool:
            self.core.place_object(tool)
        self.board = FakeBoard(JOINTS)
        self.state_pub = self.create_publisher(JointState, param('topic_name', '/icub/joint_states_raw'), 10)
        self.image_pub = self.create_publisher(Image, param('image_topic', '/icub/cam/right/image'), 10)
        self.info_pub = self.create_publisher(CameraInfo, param('camera_info_topic', '/icub/cam/right/camera_info'), 10)
        self.create_subscription(Position, f'{prefix}/position', self._on_position, 10)
        self.create_subscription(PositionDirect, f'{prefix}/position_direct', self._on_direct, 10)
        self.create_subscription(Velocity, f'{prefix}/velocity', self._on_velocity, 10)
        for kind, name, handler in ((GetJointsNames, 'get_joints_names', self._joints_names),
                                    (GetControlModes, 'get_modes', self._get_modes),
                                    (SetControlModes, 'set_modes', self._set_modes),
                                    (GetAvailableControlModes, 'get_available_modes', self._available),
                                    (GetPosition, 'get_position', self._get_position),
                                    (GetVelocity, 'get_velocity', self._get_velocity)):
            self.create_service(kind, f'{prefix}/{name}', handler)
        # One timer, as in the bridge: under load a second one (the states') starves behind it.
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.state_due = Pacer(param('period', 0.02), TICK_S).due
        self.create_timer(TICK_S, self._tick, clock=wall)
        self.get_logger().info(f'stand-in driver at {prefix}: {len(JOINTS)} joints, all in POSITION')

    def _tick(self):
        now = time.monotonic()
        self.core.advance(now)
        if self.state_due(now):
            self._publish_state()
        frame = self.core.service_camera(time.monotonic(), ZERO)
        if frame is not None:  # the frame grabber never sets the stamp
            self.image_pub.publish(image_msg(frame.rgb, ZERO, 'head_camera_optical'))
            self.info_pub.publish(camera_info_msg(self.core.world.camera.intrinsics, ZERO, 'head_camera_optical'))

    def _publish_state(self):
        robot = self.core.world.robot
        msg = JointState(name=list(JOINTS), position=[float(v) for v in robot.positions(JOINTS)],
                         velocity=[float(v) for v in robot.velocities(JOINTS)])
        seconds = self.core.sim_time   # the board's own clock, not the graph's
        msg.header.stamp = Time(sec=int(seconds), nanosec=int((seconds % 1) * 1e9))
        self.state_pub.publish(msg)

    def _apply(self, kind, targets, duration):
        if not targets:
            return
        if self.motor_log:
            with open(self.motor_log, 'a') as log:
                log.write(json.dumps({'kind': kind, 'targets': targets}) + '\n')
        self.core.world.robot.command(targets, duration, self.core.world.time)

    def _on_position(self, msg):
        targets = self.board.position(msg)
        if targets:
            here = dict(zip(JOINTS, self.core.world.robot.positions(JOINTS)))
            self._apply('position', targets, max(abs(v - here[n]) / max(self.board.speeds[n], 1e-6)
                                                 for n, v in targets.items()))

    def _on_direct(self, msg):
        self._apply('position_direct', self.board.position_direct(msg), 0.0)

    def _on_velocity(self, msg):
        chosen = self.board.selected(msg.names, msg.velocities, msg.ref_accelerations)
        if chosen:  # a second of motion at that velocity, for joints in VELOCITY
            here = dict(zip(JOINTS, self.core.world.robot.positions(JOINTS)))
            self._apply('velocity', {n: here[n] + v for n, (v, _) in chosen.items()
                                     if self.board.modes[n] == 'VELOCITY'}, 1.0)

    def _joints_names(self, request, response):
        indexes = list(request.joint_indexes) or list(range(len(JOINTS)))
        if any(not 0 <= i < len(JOINTS) for i in indexes):
            response.response = 'INVALID'
            return response
        response.names, response.response = [JOINTS[i] for i in indexes], 'OK'
        return response

    def _values(self, request, response, field, values):
        names = list(request.names) or list(JOINTS)
        if any(n not in JOINTS for n in names):
            response.response = 'NAMES_ERROR'
            return response
        by_name = dict(zip(JOINTS, values))
        setattr(response, field, [by_name[n] for n in names])
        response.response = 'OK'
        return response

    def _get_modes(self, request, response):
        return self._values(request, response, 'modes', [self.board.modes[n] for n in JOINTS])

    def _get_position(self, request, response):
        return self._values(request, response, 'positions', [float(v) for v in self.core.world.robot.positions(JOINTS)])

    def _get_velocity(self, request, response):
        velocities = [float(v) for v in self.core.world.robot.velocities(JOINTS)]
        return self._values(request, response, 'velocities', velocities)

    def _set_modes(self, request, response):
        response.response = self.board.set_modes(request.names, request.modes)
        return response

    def _available(self, request, response):
        response.modes, response.response = list(SETTABLE[1:] if request.only_implemented else SETTABLE), 'OK'
        return response

    def destroy_node(self):
        self.core.close()
        return super().destroy_node()


# The robot's side of the control path: real-time priority where permitted, as the bridge has.
main = main_for(FakeControlBoardNws, 'fake_controlboard_nws', realtime_path=True)

if __name__ == '__main__':
    main()
