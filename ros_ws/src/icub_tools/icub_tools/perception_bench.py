"""The perception benchmark (scripts/bench_perception.sh): one JSON line.

exact_feature_rate: each of the lexicon's tools at `placements` seeded random positions and
yaws inside PLACEMENT_X/PLACEMENT_Y, the neck at a random start pose (within +-10 degrees);
one gaze shift of the tracker's own law brings the tool to the image centre (as the running
graph does), and the frame seen then is classified. Plus `arm_placements` per tool with the
right arm raised over the table. A frame counts as exact only when all 16 features equal
icub_sim.features.tool_features of the placed tool: withheld features count as failures.
Frames where the arm really hides part of the tool (PyBullet's segmentation mask, ground
truth used only here) are counted apart: withholding is right there, and a single wrong
feature vector among them makes the rate 0.
ms_per_frame: mean wall time of ObjectDetector.detect over every frame of the run.
settle_s: the worst, over start poses of the neck on the +-20 degree grid and a few tools
and spots, of the time until the centroid stays within 10 px of the image centre, in the
simulated-time closed loop of closed_loop.py.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
import pybullet

from head_tracker.control import TrackerParams
from icub_sim.features import tool_features
from icub_sim.robot import ARM_JOINTS, HEAD_LINK, quiet_stdio
from icub_sim.world import PLACEMENT_X, PLACEMENT_Y, TABLE_TOP_Z, World
from object_detector.calibrate import DEFAULT_MODEL_PATH
from object_detector.detector import ObjectDetector, Status
from object_detector.shape_model import ShapeModel
from perception_geometry.eye_kinematics import EyeKinematics

from .closed_loop import ClosedLoop, make_tracker

# Right-arm poses that bring forearm and hand over the table, into the camera's view: four
# chosen by hand (the forearm across the table), four IK solutions (icub_sim.kinematics) for
# Table 1 targets (CHOP, HIT, SLICE, SCRAWL) with the paper's hand orientation.
RAISED_ARM_POSES = (
    (-0.8, 0.3, 0.0, 1.2, 0.0, 0.0, 0.0),
    (0.0434, 0.7758, 0.4102, 1.5076, -0.6593, -0.3933, 0.1307),
    (-1.0, 0.2, 0.3, 0.8, 0.0, 0.0, 0.0),
    (-0.3624, 0.8051, 0.4858, 1.3488, -0.629, -0.2853, 0.371),
    (-0.6, 0.5, 0.5, 1.5, 0.0, 0.0, 0.0),
    (-0.0192, 0.7069, 0.5097, 1.5812, -0.5658, -0.5176, 0.2136),
    (-0.6, 0.5, 0.6, 1.2, -0.5, -0.3, 0.0),
    (0.1202, 0.9184, 0.1109, 1.2259, -0.7666, 0.0244, 0.054),
)
OCCLUDED_BELOW = 1.0  # occluded: the arm hides at least one of the tool's pixels
SETTLE_TOLERANCE_PX = 10.0
SEGMENTATION = 4  # index of the segmentation mask in getCameraImage's result


class TimedDetector:
    """The detector, timing every call."""

    def __init__(self, detector: ObjectDetector):
        self.detector = detector
        self.plane = detector.plane
        self.seconds: list[float] = []

    def detect(self, rgb, eye):
        start = time.perf_counter()
        detection = self.detector.detect(rgb, eye)
        self.seconds.append(time.perf_counter() - start)
        return detection


def visible_tool_pixels(world: World) -> int:
    """Ground truth for the benchmark only: the tool's pixels in PyBullet's segmentation mask."""
    k = world.camera.intrinsics
    result = world.client.getCameraImage(
        k.width, k.height, world.camera.view_matrix(*world.robot.link_pose(HEAD_LINK)),
        k.projection_matrix(), renderer=pybullet.ER_TINY_RENDERER)
    return int(np.count_nonzero(np.asarray(result[SEGMENTATION]).reshape(k.height, k.width) == world.tool_id))


def arm_occludes_tool(world: World, arm) -> bool:
    with_arm = visible_tool_pixels(world)
    world.robot.reset({j: 0.0 for j in ARM_JOINTS})
    without_arm = visible_tool_pixels(world)
    world.robot.reset(dict(zip(ARM_JOINTS, arm)))
    return with_arm < OCCLUDED_BELOW * without_arm


def features_benchmark(world, kinematics, detector, rng, placements, arm_placements):
    limits = {j: world.robot.limits(j) for j in ('neck_pitch', 'neck_yaw')}
    tracker = make_tracker(kinematics, detector.plane.camera_matrix, limits, TrackerParams(),
                           detector.plane.height)
    counts = {'frames': 0, 'exact': 0, 'wrong': 0, 'withheld': 0,
              'arm_frames': 0, 'arm_exact': 0, 'arm_wrong': 0, 'arm_withheld': 0,
              'occluded': 0, 'occluded_wrong': 0}
    confusions: dict[str, int] = {}
    for tool in world.lexicon.tools:
        jobs = [None] * placements + [RAISED_ARM_POSES[k % len(RAISED_ARM_POSES)] for k in range(arm_placements)]
        for arm in jobs:
            world.robot.reset({j: 0.0 for j in ARM_JOINTS} if arm is None else dict(zip(ARM_JOINTS, arm)))
            world.place_tool(tool.name, rng.uniform(*PLACEMENT_X), rng.uniform(*PLACEMENT_Y),
                             rng.uniform(-math.pi, math.pi))
            neck = {'neck_pitch': rng.uniform(-0.17, 0.17), 'neck_yaw': rng.uniform(-0.17, 0.17),
                    'neck_roll': 0.0}
            world.robot.reset(neck)
            detection = detector.detect(world.render(), kinematics.eye_pose(neck))
            if detection.blob is None:  # out of view from there: look from the neck's zero
                neck = {name: 0.0 for name in neck}
                world.robot.reset(neck)
                detection = detector.detect(world.render(), kinematics.eye_pose(neck))
            if detection.blob is not None:
                shift = tracker.solve(neck, detection.blob.centroid, tracker.params.centre)
                neck = {**neck, **tracker.bounded(neck, shift)}
                world.robot.reset(neck)
                detection = detector.detect(world.render(), kinematics.eye_pose(neck))
            prefix = 'arm_' if arm is not None else ''
            if arm is not None and arm_occludes_tool(world, arm):
                # The arm hides part of the tool: no features is right, wrong ones are not.
                counts['occluded'] += 1
                if detection.status is Status.TOOL and not np.array_equal(detection.features,
                                                                          tool_features(tool)):
                    counts['occluded_wrong'] += 1
                continue
            counts[prefix + 'frames'] += 1
            if detection.status is not Status.TOOL:
                counts[prefix + 'withheld'] += 1
                key = f'{tool.name}->{detection.status.value}'
            elif np.array_equal(detection.features, tool_features(tool)):
                counts[prefix + 'exact'] += 1
                continue
            else:
                counts[prefix + 'wrong'] += 1
                key = f'{tool.name}->{"big" if detection.big else "small"} {detection.colour} {detection.shape}'
            confusions[key] = confusions.get(key, 0) + 1
    world.robot.reset({j: 0.0 for j in ARM_JOINTS})
    return counts, confusions


def settle_benchmark(world, kinematics, detector, rng, spots, duration):
    loop = ClosedLoop(world, kinematics, detector)
    d = math.radians(20.0)
    starts = [(p, y) for p in (-d, 0.0, d) for y in (-d, 0.0, d) if (p, y) != (0.0, 0.0)]
    tools = [t.name for t in world.lexicon.tools]
    times, not_in_view, failed = [], 0, 0
    for k in range(spots):
        tool = tools[(5 * k) % len(tools)]
        world.place_tool(tool, rng.uniform(*PLACEMENT_X), rng.uniform(*PLACEMENT_Y),
                         rng.uniform(-math.pi, math.pi))
        for pitch, yaw in starts:
            trial = loop.run({'neck_pitch': pitch, 'neck_yaw': yaw}, duration)
            if not trial.frames or trial.frames[0].error_px is None:
                not_in_view += 1  # nothing to track from this pose: not the tracker's case
                continue
            settle = trial.settle_time(SETTLE_TOLERANCE_PX)
            if settle is None:
                failed += 1
            else:
                times.append(settle)
    return times, not_in_view, failed, len(starts) * spots


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description='perception benchmark: one JSON line')
    parser.add_argument('--placements', type=int, default=24, help='random placements per tool')
    parser.add_argument('--arm-placements', type=int, default=8, help='per tool, arm over the table')
    parser.add_argument('--settle-spots', type=int, default=3, help='tool spots for the settle test')
    parser.add_argument('--settle-duration', type=float, default=3.0)
    parser.add_argument('--seed', type=int, default=2017)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    with quiet_stdio():  # PyBullet greets on stdout: keep it to the one JSON line
        world = World.create()
        kinematics = EyeKinematics.load()
    detector = TimedDetector(ObjectDetector(world.lexicon, ShapeModel.load(DEFAULT_MODEL_PATH),
                                            world.camera.intrinsics.matrix(), TABLE_TOP_Z))
    try:
        counts, confusions = features_benchmark(world, kinematics, detector, rng, args.placements,
                                                args.arm_placements)
        times, not_in_view, failed, trials = settle_benchmark(world, kinematics, detector, rng,
                                                              args.settle_spots, args.settle_duration)
    finally:
        world.close()
        kinematics.close()
    frames = counts['frames'] + counts['arm_frames']
    exact = counts['exact'] + counts['arm_exact']
    result = {
        'exact_feature_rate': round(exact / frames, 4) if counts['occluded_wrong'] == 0 else 0.0,
        'ms_per_frame': round(1000.0 * float(np.mean(detector.seconds)), 2),
        'settle_s': None if failed or not times else round(max(times), 3),
        'frames': frames, 'exact': exact, 'wrong': counts['wrong'] + counts['arm_wrong'],
        'withheld': counts['withheld'] + counts['arm_withheld'],
        'arm_frames': counts['arm_frames'], 'arm_exact': counts['arm_exact'],
        'arm_occluded_frames': counts['occluded'], 'arm_occluded_wrong': counts['occluded_wrong'],
        'errors': confusions,
        'ms_per_frame_p95': round(1000.0 * float(np.percentile(detector.seconds, 95)), 2),
        'settle_trials': trials, 'settle_failed': failed, 'settle_not_in_view': not_in_view,
        'settle_median_s': round(float(np.median(times)), 3) if times else None,
        'settle_time_base': 'simulated (240 Hz physics, 15 Hz camera, 60 ms frame latency)',
        'seed': args.seed,
    }
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
