"""The bridge's core: the world in real time, commands applied to it, frames from the renderer.

No rclpy here: the node calls these methods from its timers and subscriptions and turns what
they return into messages and log lines, so all of this runs (and is tested) without a graph.
Time is passed in (seconds of a monotonic clock), never read here.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from icub_sim.camera import RENDERERS
from icub_sim.lexicon import load_lexicon, repo_root
from icub_sim.render_process import RenderPool, RenderSettings
from icub_sim.robot import ARM_JOINTS, DEFAULT_MODEL, NECK_JOINTS, TORSO_JOINTS
from icub_sim.world import TIME_STEP, World

from .commands import JointCommand, ObjectCommand, RobotCommandError, parse_object_command, validate_joint_command

# The right hand at the lexicon's home (-0.29, 0.16, 0.0) with the Table 1 orientation,
# from damped least-squares IK on the 7 arm joints (torso at zero), started mid-range;
# position error < 1e-7 m. Used only when there is no data set to take home from.
HOME_ARM_POSITIONS = (-0.4414, 0.7528, 0.7621, 1.0091, -0.7870, -0.2753, 0.0139)
DEFAULT_DATASET = Path('data') / 'dataset_v1.json'
NECK_ZERO = (0.0, 0.0, 0.0)
PUBLISHED_JOINTS = ARM_JOINTS + NECK_JOINTS + TORSO_JOINTS
# More lag than this (a stalled process, a suspended laptop) is dropped, not caught up:
# replaying seconds of physics at once would freeze the joint stream while it runs.
MAX_LAG_S = 0.25
# More workers than cores only queue behind each other (and behind physics).
MAX_RENDER_WORKERS = 4


def home_arm_positions(dataset_path: str | Path | None = None) -> tuple[tuple[float, ...], str]:
    """The arm joints every recorded sequence starts from, and where they came from.

    The data set's `recording.home_joints_rad` (docs/dataset.md), so that the robot starts
    where the network's trajectories do; HOME_ARM_POSITIONS when there is no usable data set.
    """
    path = Path(dataset_path) if dataset_path else repo_root() / DEFAULT_DATASET
    try:
        home = json.loads(path.read_text())['recording']['home_joints_rad']
        home = tuple(float(v) for v in home)
    except (OSError, ValueError, KeyError, TypeError) as err:
        return HOME_ARM_POSITIONS, f'built-in IK home ({path}: {type(err).__name__}: {err})'
    if len(home) != len(ARM_JOINTS) or not all(math.isfinite(v) for v in home):
        return HOME_ARM_POSITIONS, f'built-in IK home ({path}: home_joints_rad is not 7 numbers)'
    return home, f'home_joints_rad of {path}'


@dataclass(frozen=True)
class BridgeConfig:
    model: str = DEFAULT_MODEL
    lexicon_path: str | None = None
    start_arm: tuple[float, ...] = HOME_ARM_POSITIONS
    start_neck: tuple[float, ...] = NECK_ZERO
    arm_duration: float = 1.0
    neck_duration: float = 0.75
    camera_period: float = 1.0 / 15.0
    cull_hidden: bool = True
    # EGL on llvmpipe costs about 0.7 of a TinyRenderer frame's CPU and the detector is as
    # exact on its frames (docs/world_and_bridge.md). One worker keeps 15 Hz; 30 Hz needs
    # two (a frame takes 36 ms of a core), each a second of CPU to start and 400 MB.
    renderer: str = 'egl'       # 'egl' (EGL plugin on Mesa llvmpipe) or 'tiny' (TinyRenderer)
    render_workers: int = 1     # processes drawing alternate frames
    # Simulated seconds per wall-clock second: 1 is real time, 0.5 half speed, 2 twice as
    # fast. With use_sim_time the graph's clocks follow the physics (the bridge's /clock).
    real_time_factor: float = 1.0

    def check(self) -> None:
        if len(self.start_arm) != len(ARM_JOINTS):
            raise ValueError(f'start_arm needs {len(ARM_JOINTS)} values ({", ".join(ARM_JOINTS)}), '
                             f'got {len(self.start_arm)}')
        if len(self.start_neck) != len(NECK_JOINTS):
            raise ValueError(f'start_neck needs {len(NECK_JOINTS)} values ({", ".join(NECK_JOINTS)}), '
                             f'got {len(self.start_neck)}')
        if not all(math.isfinite(v) for v in (*self.start_arm, *self.start_neck)):
            raise ValueError('start_arm and start_neck must be finite')
        for name, value in (('arm_duration', self.arm_duration), ('neck_duration', self.neck_duration),
                            ('camera_period', self.camera_period)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number of seconds, got {value}')
        if not (math.isfinite(self.real_time_factor) and self.real_time_factor > 0):
            raise ValueError('real_time_factor must be a positive number (simulated seconds per wall '
                             f'second), got {self.real_time_factor}')
        if self.renderer not in RENDERERS:
            raise ValueError(f'renderer must be one of {", ".join(RENDERERS)}, got {self.renderer!r}')
        if not (isinstance(self.render_workers, int) and 1 <= self.render_workers <= MAX_RENDER_WORKERS):
            raise ValueError(f'render_workers must be an integer from 1 to {MAX_RENDER_WORKERS}, '
                             f'got {self.render_workers!r}')


class Pacer:
    """Whether a stream is due at a tick, for a stream polled by a timer as fast as it or faster.

    Paced from its own schedule, not from the tick that sent it, so the rate is the period's
    however the ticks jitter; a tick is taken as on time within half a tick period of the
    schedule (the timer fires at its schedule or a little after, never early by more). After
    a stall longer than a period the schedule restarts from now: missed samples are not
    sent in a burst, since each would only repeat the latest state.
    """

    def __init__(self, period: float, tick_period: float):
        if not (math.isfinite(period) and math.isfinite(tick_period) and 0 < tick_period <= period):
            raise ValueError(f'a Pacer needs 0 < tick_period <= period, got {tick_period} and {period}')
        self.period = period
        self.slack = tick_period / 2
        self.next_at: float | None = None

    def due(self, now: float) -> bool:
        if self.next_at is not None and now < self.next_at - self.slack:
            return False
        behind = self.next_at is None or now - self.next_at > self.period
        self.next_at = (now if behind else self.next_at) + self.period
        return True


@dataclass(frozen=True)
class Frame:
    rgb: object          # HxWx3 uint8 numpy array
    tag: object          # whatever the caller gave when the frame was asked for (its stamp)


class BridgeCore:
    """One World stepped in real time, and render workers drawing its snapshots."""

    def __init__(self, world: World, renderer: RenderPool, config: BridgeConfig):
        self.world = world
        self.renderer = renderer
        self.config = config
        self.arm_limits = {n: world.robot.limits(n) for n in ARM_JOINTS}
        self.neck_limits = {n: world.robot.limits(n) for n in NECK_JOINTS}
        self._wall_origin: float | None = None
        self._next_frame_at = 0.0
        self.dropped_lag_s = 0.0

    @classmethod
    def create(cls, config: BridgeConfig) -> 'BridgeCore':
        config.check()
        # The workers load their replicas while this process loads the physics world.
        settings = RenderSettings(config.model, config.lexicon_path, config.cull_hidden, config.renderer)
        renderer = RenderPool(settings, workers=config.render_workers)
        renderer.start()
        try:
            world = World.create(load_lexicon(config.lexicon_path), config.model)
        except Exception:
            renderer.close()
            raise
        start = dict(zip(ARM_JOINTS, config.start_arm)) | dict(zip(NECK_JOINTS, config.start_neck))
        world.robot.reset(start)
        return cls(world, renderer, config)

    # --- time ---------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        """Seconds of physics simulated since the bridge started: what /clock publishes."""
        return self.world.time

    def advance(self, wall_now: float) -> int:
        """Step physics until simulated time catches up with the wall clock (scaled by
        real_time_factor); returns the steps. Lag beyond MAX_LAG_S of simulated time is dropped."""
        factor = self.config.real_time_factor
        if self._wall_origin is None:
            self._wall_origin = wall_now - self.world.time / factor
        behind = (wall_now - self._wall_origin) * factor - self.world.time
        if behind > MAX_LAG_S:
            self._wall_origin += (behind - MAX_LAG_S) / factor
            self.dropped_lag_s += behind - MAX_LAG_S
            behind = MAX_LAG_S
        steps = int(behind / TIME_STEP)
        self.world.step(steps)
        return steps

    # --- commands -----------------------------------------------------------------------
    def command_arm(self, names, positions) -> JointCommand:
        command = validate_joint_command(names, positions, self.arm_limits, 'right arm')
        self.world.robot.command(command.targets, self.config.arm_duration, self.world.time)
        return command

    def command_neck(self, names, positions) -> JointCommand:
        command = validate_joint_command(names, positions, self.neck_limits, 'head')
        self.world.robot.command(command.targets, self.config.neck_duration, self.world.time)
        return command

    def place_object(self, text: str) -> ObjectCommand:
        """Apply a /sim/object string; RobotCommandError (a ValueError) if malformed or off the table."""
        command = parse_object_command(text, self.world.lexicon.object_words)
        if command.tool is None:
            self.world.clear_tool()
        else:
            self.world.place_tool(command.tool, command.x, command.y, command.yaw)
        return command

    def grip(self, text: str) -> str:
        """Apply a grasp string: `power` or `precision` takes the tool into the hand,
        `release` puts it back on the table. RobotCommandError if it cannot be done now."""
        word = text.strip().lower()
        try:
            if word == 'release':
                return 'released' if self.world.release_tool() else 'nothing to release'
            self.world.grasp_tool(word)
        except ValueError as err:
            raise RobotCommandError(str(err)) from None
        return f'{self.world.tool_name} in a {word} grip'

    # --- state --------------------------------------------------------------------------
    def joint_state(self):
        robot = self.world.robot
        return PUBLISHED_JOINTS, robot.positions(PUBLISHED_JOINTS), robot.velocities(PUBLISHED_JOINTS)

    def service_camera(self, wall_now: float, tag) -> Frame | None:
        """Collect a finished frame (returned) and ask for the next one when it is due.

        The frame carries the tag given when it was asked for: the moment it shows. Raises
        RenderError when the worker is gone (restart_renderer() brings a new one).
        """
        frame = None
        if self.renderer.poll():
            frame = Frame(*self.renderer.receive())
        if wall_now >= self._next_frame_at and self.renderer.can_request():
            self.renderer.request(self.world.snapshot(), tag)
            # Paced from the request, not from now, so the rate is the parameter's as long as
            # a frame takes less than a period (per worker); slower frames go out back to back.
            self._next_frame_at = max(self._next_frame_at + self.config.camera_period,
                                      wall_now - self.config.camera_period)
        return frame

    def restart_renderer(self) -> None:
        self.renderer.close(timeout=1.0)
        self.renderer = RenderPool(self.renderer.settings, self.renderer.intrinsics,
                                   len(self.renderer.workers)).start()

    def close(self) -> None:
        self.renderer.close()
        self.world.close()
