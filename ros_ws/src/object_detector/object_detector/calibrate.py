"""object_detector_calibrate: learn the shape prototypes and the size threshold from renders.

Renders every lexicon tool on a fixed grid of table positions and yaws (deterministic: the
same grid, the same renderer, the same file), runs the detector's own segmentation and
descriptor on each view and writes data/perception/shape_model.json. Takes about half a
minute; the committed file is what the node loads by default.
"""
from __future__ import annotations

import argparse
import math
import sys
import time

from icub_sim.lexicon import load_lexicon, repo_root
from icub_sim.robot import NECK_JOINTS
from icub_sim.world import PLACEMENT_X, PLACEMENT_Y, TABLE_TOP_Z, World
from perception_geometry.eye_kinematics import EyeKinematics
from perception_geometry.table_geometry import TablePlane

from .descriptors import NAMES
from .detector import DetectorParams, measure_silhouette
from .segmentation import find_tool
from .shape_model import ShapeModel

DEFAULT_MODEL_PATH = repo_root() / 'data' / 'perception' / 'shape_model.json'


def calibration_poses(yaw_count: int = 8):
    """(x, y, yaw): the placement area's corners and centre, each at yaw_count yaws."""
    xs, ys = PLACEMENT_X, PLACEMENT_Y
    spots = [(xs[0], ys[0]), (xs[0], ys[1]), (xs[1], ys[0]), (xs[1], ys[1]),
             ((xs[0] + xs[1]) / 2, (ys[0] + ys[1]) / 2)]
    return [(x, y, 2 * math.pi * k / yaw_count + 0.1) for x, y in spots for k in range(yaw_count)]


def collect(world: World, kinematics: EyeKinematics, params: DetectorParams, poses, log=print):
    """Descriptors, shape labels, areas and big flags of every tool at every pose."""
    lexicon = world.lexicon
    plane = TablePlane(world.camera.intrinsics.matrix(), TABLE_TOP_Z + params.tool_top_height)
    world.robot.reset({name: 0.0 for name in NECK_JOINTS})
    eye = kinematics.eye_pose({name: 0.0 for name in NECK_JOINTS})
    descriptors, labels, areas, big = [], [], [], []
    for tool in lexicon.tools:
        seen = []
        for x, y, yaw in poses:
            world.place_tool(tool.name, x, y, yaw)
            blob = find_tool(world.render(), params.segmentation)
            if blob is None or blob.touches_border or blob.touches_arm:
                continue  # a view cut by the image border teaches nothing about the shape
            descriptor, area = measure_silhouette(plane, blob, eye, params)
            descriptors.append(descriptor)
            labels.append(tool.shape_index)
            areas.append(area)
            big.append(tool.is_big)
            seen.append(area)
        if len(seen) < len(poses) // 2:
            raise RuntimeError(f'{tool.name} was seen whole in only {len(seen)} of {len(poses)} views')
        log(f'{tool.name:7s} {tool.shape:9s} {len(seen):3d} views, area {min(seen):5.1f}'
            f'..{max(seen):5.1f} cm2')
    world.clear_tool()
    return descriptors, labels, areas, big


def calibrate(world: World, kinematics: EyeKinematics, params: DetectorParams = DetectorParams(),
              yaw_count: int = 8, log=print) -> ShapeModel:
    data = collect(world, kinematics, params, calibration_poses(yaw_count), log)
    return ShapeModel.fit(world.lexicon.shapes, NAMES, *data)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=str(DEFAULT_MODEL_PATH))
    parser.add_argument('--yaws', type=int, default=8, help='yaws per position')
    args = parser.parse_args(argv)
    start = time.monotonic()
    world = World.create(load_lexicon())
    kinematics = EyeKinematics.load()
    try:
        model = calibrate(world, kinematics, yaw_count=args.yaws)
    finally:
        world.close()
        kinematics.close()
    model.save(args.out)
    print(f'wrote {args.out}: {len(model.labels)} views of {len(model.shapes)} shapes, big >= '
          f'{model.big_area_cm2:.1f} cm2, {time.monotonic() - start:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
