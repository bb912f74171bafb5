"""The detector and the tracker in a closed loop with the simulated robot, in simulated time.

No ROS graph: one World is stepped at 240 Hz; every `camera_period` a frame is rendered (it
shows the world at that moment, as the bridge's frames do) and delivered `render_latency`
later to the detector, whose target goes to the tracker together with the neck angles of the
frame's moment; the tracker's goals are executed as the bridge executes a head command
(robot.command over `move_duration`, minimum jerk). Deterministic: the same trial gives the
same numbers on any machine, however loaded. Used by the benchmark and the tests.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from head_tracker.control import HeadTracker, TrackerParams
from head_tracker.gaze import PITCH, YAW, solve_gaze
from icub_sim.robot import NECK_JOINTS
from icub_sim.world import TABLE_TOP_Z, World
from object_detector.detector import ObjectDetector, Status
from perception_geometry.eye_kinematics import EyeKinematics
from perception_geometry.table_geometry import TOOL_TOP_HEIGHT, TablePlane


@dataclass(frozen=True)
class LoopTiming:
    camera_period: float = 1.0 / 15.0   # the bridge's camera rate
    render_latency: float = 0.06        # frame request -> image at the detector (measured 35-110 ms)


@dataclass
class Frame:
    stamp: float                 # s since the trial began: the moment the frame shows
    error_px: float | None       # centroid distance from the image centre; None: no blob
    status: Status


@dataclass
class Trial:
    frames: list[Frame] = field(default_factory=list)
    commands: list[tuple[float, dict]] = field(default_factory=list)

    def settle_time(self, tolerance_px: float) -> float | None:
        """The first moment from which every frame shows the centroid within tolerance."""
        settled = None
        for frame in self.frames:
            ok = frame.error_px is not None and frame.error_px <= tolerance_px
            if ok and settled is None:
                settled = frame.stamp
            elif not ok:
                settled = None
        return settled


def make_tracker(kinematics: EyeKinematics, camera_matrix, limits: dict,
                 params: TrackerParams = TrackerParams(), plane_height: float = TABLE_TOP_Z + TOOL_TOP_HEIGHT):
    plane = TablePlane(camera_matrix, plane_height)

    def solve(neck, pixel, centre):
        return solve_gaze(kinematics.eye_pose, plane, neck, pixel, centre)
    return HeadTracker(solve, limits, params)


class ClosedLoop:
    def __init__(self, world: World, kinematics: EyeKinematics, detector: ObjectDetector,
                 tracker_params: TrackerParams = TrackerParams(), timing: LoopTiming = LoopTiming()):
        self.world = world
        self.kinematics = kinematics
        self.detector = detector
        self.tracker_params = tracker_params
        self.timing = timing
        self.limits = {j: world.robot.limits(j) for j in (PITCH, YAW)}

    def run(self, neck_start: dict, duration: float) -> Trial:
        world, timing = self.world, self.timing
        tracker = make_tracker(self.kinematics, self.detector.plane.camera_matrix, self.limits,
                               self.tracker_params, self.detector.plane.height)
        world.robot.reset({name: neck_start.get(name, 0.0) for name in NECK_JOINTS})
        trial, origin = Trial(), world.time
        pending, next_frame = None, 0.0
        while world.time - origin < duration:
            now = world.time - origin
            if pending is not None and now >= pending[0]:
                self._deliver(tracker, trial, now, *pending[1:])
                pending = None
            if pending is None and now >= next_frame:
                neck = dict(zip(NECK_JOINTS, world.robot.positions(NECK_JOINTS)))
                pending = (now + timing.render_latency, now, world.render(), neck)
                next_frame += timing.camera_period
            tracker.tick(now)
            world.step(1)
        return trial

    def _deliver(self, tracker: HeadTracker, trial: Trial, now: float, stamp: float, rgb, neck):
        detection = self.detector.detect(rgb, self.kinematics.eye_pose(neck))
        blob = detection.blob
        cx, cy = self.tracker_params.centre
        error = None if blob is None else math.hypot(blob.centroid[0] - cx, blob.centroid[1] - cy)
        trial.frames.append(Frame(stamp, error, detection.status))
        if blob is None:
            return
        decision = tracker.on_target(now, stamp, *blob.centroid, neck)
        if decision.command is not None:
            self.world.robot.command(decision.command, self.tracker_params.move_duration, self.world.time)
            trial.commands.append((now, decision.command))
