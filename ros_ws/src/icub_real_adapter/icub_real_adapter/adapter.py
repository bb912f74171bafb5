"""The adapter's rules without ROS: what the driver must offer, and each command as it will
reach the robot.

The real driver (yarp-devices-ros2's controlBoard_nws_ros2) checks nothing: it drops a message
naming a joint it does not know and acts on NaN, on a target past a limit and on a jump. So
every command is held to the bridge's own rule first (icub_sim.joint_commands: names, finite
positions, lengths, URDF limits), and only then becomes a Position (a move at a speed that
takes move_time) or, opted in, a PositionDirect (a set-point at most max_step from where the
joint was last measured).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from icub_sim.joint_commands import RobotCommandError, validate_joint_command
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS, TORSO_JOINTS

GROUPS = {'right arm': ARM_JOINTS, 'head': NECK_JOINTS}
COMMANDED = ARM_JOINTS + NECK_JOINTS
# The graph's joint states, in the bridge's order: the perception nodes also need the torso
# (the camera's pose), which the adapter reads but never commands.
PUBLISHED = ARM_JOINTS + NECK_JOINTS + TORSO_JOINTS
MODES = ('POSITION', 'POSITION_DIRECT')
OK = 'OK'
# The driver's names under its msgs_name (controlBoard_nws_ros2, yarp-devices-ros2 v2.0.0).
POSITION_TOPIC, DIRECT_TOPIC, VELOCITY_TOPIC = 'position', 'position_direct', 'velocity'
SERVICES = ('get_joints_names', 'get_modes', 'set_modes', 'get_position', 'get_velocity', 'get_available_modes')
PLACEMENT_REFUSAL = ('this graph drives a real iCub: the table is set by hand, sim/object moves nothing '
                     '(docs/real_icub.md)')


class AdapterError(RuntimeError):
    """The driver is not what the adapter needs; the text says what is missing or wrong."""


@dataclass(frozen=True)
class AdapterConfig:
    mode: str = 'POSITION'
    move_time: float = 0.2      # s: a Position command's move takes this long (its ref speeds)
    min_speed: float = 0.02     # rad/s: a tiny move still goes at this speed (0 is not a speed)
    max_speed: float = 1.0      # rad/s: no joint is asked to move faster
    max_step: float = 0.05      # rad: POSITION_DIRECT set-points stay this close to the measured joint
    torso: tuple[float, ...] = (0.0, 0.0, 0.0)  # rad: published when the driver has no torso

    def check(self) -> None:
        if self.mode not in MODES:
            raise AdapterError(f'mode must be {" or ".join(MODES)}, not {self.mode!r}')
        if not 0.0 < self.min_speed <= self.max_speed:
            raise AdapterError(f'need 0 < min_speed <= max_speed, not {self.min_speed:g} and {self.max_speed:g}')
        if len(self.torso) != len(TORSO_JOINTS) or not all(math.isfinite(v) for v in self.torso):
            raise AdapterError(f'torso_positions needs {len(TORSO_JOINTS)} finite values ({", ".join(TORSO_JOINTS)})')


@dataclass(frozen=True)
class DriverCommand:
    """What goes to the driver: a Position (with ref_velocities) or a PositionDirect."""
    direct: bool
    names: tuple[str, ...]
    positions: tuple[float, ...]
    ref_velocities: tuple[float, ...] = ()
    warnings: tuple[str, ...] = ()


def check_driver_joints(offered, needed=COMMANDED) -> None:
    """AdapterError naming the needed joints the driver's get_joints_names did not list."""
    missing = [n for n in needed if n not in set(offered)]
    if missing:
        raise AdapterError(f'the driver has no joint(s) {", ".join(missing)} (it offers '
                           f'{", ".join(offered) or "none"}): map them in its remapper (docs/real_icub.md)')


def check_reply(service: str, response: str, description: str) -> None:
    """AdapterError unless a driver service answered OK."""
    if response != OK:
        raise AdapterError(f'{service} answered {response!r}{f" ({description})" if description else ""}')


def check_modes(names, modes, wanted: str) -> None:
    """AdapterError naming each joint get_modes does not report in `wanted`."""
    if len(modes) != len(names):
        raise AdapterError(f'get_modes gave {len(modes)} modes for {len(names)} joints')
    wrong = [f'{n}={m}' for n, m in zip(names, modes) if m != wanted]
    if wrong:
        raise AdapterError(f'after set_modes {wanted}, get_modes reports {", ".join(wrong)}')


class Commands:
    """The graph's joint commands held to the rule, and the driver's joint states read back."""

    def __init__(self, config: AdapterConfig, limits: dict[str, tuple[float, float]], offered):
        config.check()
        self.config, self.limits, self.offered = config, dict(limits), set(offered)
        self.measured: dict[str, float] = {}
        self.torso_assumed = not set(TORSO_JOINTS) <= self.offered

    def joint_state(self, names, positions, velocities):
        """The driver's state in the graph's joint order ((names, positions, velocities)), the
        torso assumed where the driver has none; None for a message without every needed joint."""
        if len(positions) != len(names) or (velocities and len(velocities) != len(names)):
            return None
        by_name = dict(zip(names, positions))
        speeds = dict(zip(names, velocities)) if velocities else {}
        if self.torso_assumed:
            for name, value in zip(TORSO_JOINTS, self.config.torso):
                by_name.setdefault(name, value)
        if not all(n in by_name for n in PUBLISHED):
            return None
        self.measured.update({n: by_name[n] for n in COMMANDED})
        return (PUBLISHED, tuple(float(by_name[n]) for n in PUBLISHED),
                tuple(float(speeds.get(n, 0.0)) for n in PUBLISHED))

    def command(self, group: str, names, positions) -> DriverCommand:
        """The driver's command for a graph command on `group`; RobotCommandError if refused."""
        limits = {n: self.limits[n] for n in GROUPS[group]}
        checked = validate_joint_command(list(names), [float(p) for p in positions], limits, group)
        targets = {n: p for n, p in checked.targets.items() if n in self.offered}
        unmeasured = [n for n in targets if n not in self.measured]
        if unmeasured:
            raise RobotCommandError(f'{group} command before the driver reported {", ".join(unmeasured)}')
        warnings = list(checked.warnings)
        if self.config.mode == 'POSITION_DIRECT':
            step = self.config.max_step
            for name, target in targets.items():
                here = self.measured[name]
                limited = min(max(target, here - step), here + step)
                if limited != target:
                    warnings.append(f'{name}: {target:.4f} rad is more than {step:g} rad from the measured '
                                    f'{here:.4f}, limited to {limited:.4f}')
                    targets[name] = limited
            return DriverCommand(True, tuple(targets), tuple(targets.values()), (), tuple(warnings))
        speeds = tuple(min(max(abs(t - self.measured[n]) / max(self.config.move_time, 1e-3),
                               self.config.min_speed), self.config.max_speed) for n, t in targets.items())
        return DriverCommand(False, tuple(targets), tuple(targets.values()), speeds, tuple(warnings))
