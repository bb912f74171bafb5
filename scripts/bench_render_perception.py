"""Benchmark: the detector's exact-feature rate on each renderer's frames, in one run.

    .venv/bin/python scripts/bench_render_perception.py [--placements 24] [--arm-placements 8]
        [--seed 2017] [--renderers tiny,egl] [--save-renders docs/img]

The EGL renderer shades differently from the TinyRenderer the detector's shape model was
calibrated on (data/perception/shape_model.json), so a switch of renderer is only allowed
while the detector stays exact on its frames. This runs the perception benchmark's own
feature test (icub_tools.perception_bench.features_benchmark: every lexicon tool at seeded random
placements, a gaze shift to it, the arm raised over the table in some) once per renderer,
with the same seed, the same shape model and the same placements. Prints one JSON line.
--save-renders writes render_<renderer>.png of the same scene (the forearm and hand in view,
a tool on the table) for docs/world_and_bridge.md.
"""
import argparse
import json
import sys
import time
from pathlib import Path

RENDER_SCENE_TOOL = ('HAMMER', -0.31, 0.06, 0.6)  # name, x, y, yaw: the default spot
ARM_IN_VIEW = (-0.6, 0.5, 0.5, 1.5, 0.0, 0.0, 0.0)  # forearm and hand over the table's edge


def detector_rates(renderer, options):
    import numpy as np

    from icub_sim.robot import quiet_stdio
    from icub_sim.world import TABLE_TOP_Z, World
    from icub_tools.perception_bench import TimedDetector, features_benchmark
    from object_detector.calibrate import DEFAULT_MODEL_PATH
    from object_detector.detector import ObjectDetector
    from object_detector.shape_model import ShapeModel
    from perception_geometry.eye_kinematics import EyeKinematics

    with quiet_stdio():
        world = World.create(renderer=renderer)
        kinematics = EyeKinematics.load()
    detector = TimedDetector(ObjectDetector(world.lexicon, ShapeModel.load(DEFAULT_MODEL_PATH),
                                            world.camera.intrinsics.matrix(), TABLE_TOP_Z))
    start = time.monotonic()
    try:
        counts, confusions = features_benchmark(world, kinematics, detector, np.random.default_rng(options.seed),
                                                options.placements, options.arm_placements)
    finally:
        world.close()
        kinematics.close()
    frames = counts['frames'] + counts['arm_frames']
    exact = counts['exact'] + counts['arm_exact']
    return {
        'exact_feature_rate': round(exact / frames, 4) if counts['occluded_wrong'] == 0 else 0.0,
        'frames': frames, 'exact': exact, 'wrong': counts['wrong'] + counts['arm_wrong'],
        'withheld': counts['withheld'] + counts['arm_withheld'],
        'arm_frames': counts['arm_frames'], 'arm_exact': counts['arm_exact'],
        'arm_occluded_frames': counts['occluded'], 'arm_occluded_wrong': counts['occluded_wrong'],
        'errors': confusions, 'detect_ms_mean': round(1000 * float(np.mean(detector.seconds)), 2),
        'wall_s': round(time.monotonic() - start, 1)}


def save_render(renderer, folder):
    import cv2

    from icub_sim.robot import ARM_JOINTS, quiet_stdio
    from icub_sim.world import World
    with quiet_stdio():
        world = World.create(renderer=renderer)
    try:
        world.robot.reset(dict(zip(ARM_JOINTS, ARM_IN_VIEW)))
        name, x, y, yaw = RENDER_SCENE_TOOL
        world.place_tool(name, x, y, yaw)
        path = Path(folder) / f'render_{renderer}.png'
        cv2.imwrite(str(path), world.render()[:, :, ::-1])
    finally:
        world.close()
    return str(path)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--placements', type=int, default=24, help='random placements per tool')
    parser.add_argument('--arm-placements', type=int, default=8, help='per tool, arm over the table')
    parser.add_argument('--seed', type=int, default=2017)
    parser.add_argument('--renderers', default='tiny,egl', help='comma-separated: tiny, egl')
    parser.add_argument('--save-renders', metavar='DIR', help='write render_<renderer>.png there')
    options = parser.parse_args()
    renderers = [r.strip() for r in options.renderers.split(',') if r.strip()]
    bad = [r for r in renderers if r not in ('tiny', 'egl')]
    if bad or not renderers:
        parser.error(f'--renderers: unknown {", ".join(bad) or "(none given)"}; use tiny and/or egl')
    renders = [save_render(renderer, options.save_renders) for renderer in renderers] if options.save_renders else []
    results = {}
    for renderer in renderers:
        print(f'bench_render_perception: {renderer}', file=sys.stderr)
        results[renderer] = detector_rates(renderer, options)
        print(f'bench_render_perception: {renderer}: {json.dumps(results[renderer])}', file=sys.stderr)
    print(json.dumps({'seed': options.seed, 'placements': options.placements,
                      'arm_placements': options.arm_placements, 'renderers': results,
                      **({'renders': renders} if renders else {})}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
