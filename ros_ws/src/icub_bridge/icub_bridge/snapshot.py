"""icub_snapshot: put a tool on the table, move the arm home and save one camera frame as a PNG.

A small client of a running icub_bridge, used by scripts/demo.sh:
    icub_snapshot --place KNIFE --home --out out/demo_frame.png
It publishes what `ros2 topic pub --once /sim/object std_msgs/msg/String "{data: 'KNIFE'}"`
and a JointState on /icub/right_arm/command would, then waits for the arm to get there.
"""
import argparse
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import String

from icub_ros import qos
from icub_ros.clients import spin_until
from icub_ros.images import image_to_rgb
from icub_sim.robot import ARM_JOINTS

from .simulation import home_arm_positions

REACHED_RAD = 0.01


class SnapshotClient(Node):
    def __init__(self):
        super().__init__('icub_snapshot')
        self.joints = None
        self.frames = []  # (receive time, Image)
        self.create_subscription(JointState, 'icub/joint_states', self._on_joints, qos.SENSOR_SUBSCRIBER)
        self.create_subscription(Image, 'icub/camera/image_raw',
                                 lambda msg: self.frames.append((time.monotonic(), msg)),
                                 qos.SENSOR_SUBSCRIBER)
        self.object_pub = self.create_publisher(String, 'sim/object', qos.COMMAND)
        self.arm_pub = self.create_publisher(JointState, 'icub/right_arm/command', qos.COMMAND)

    def _on_joints(self, msg):
        self.joints = dict(zip(msg.name, msg.position))

    def spin_until(self, predicate, timeout):
        return spin_until(self, predicate, timeout)


def arm_error(joints, targets):
    return max(abs(joints[name] - value) for name, value in targets.items())


def save_png(rgb: np.ndarray, path: Path) -> None:
    import cv2
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1])):
        raise OSError(f'could not write {path}')


def run(client: SnapshotClient, args) -> int:
    log = client.get_logger()
    if not client.spin_until(lambda: client.joints is not None and client.frames, args.timeout):
        log.error(f'no joint states or camera frames from icub_bridge within {args.timeout:.0f} s')
        return 1
    if args.place:
        client.spin_until(lambda: client.object_pub.get_subscription_count() > 0, args.timeout)
        client.object_pub.publish(String(data=args.place))
        log.info(f'placed {args.place!r}')
    if args.home:
        client.spin_until(lambda: client.arm_pub.get_subscription_count() > 0, args.timeout)
        targets = dict(zip(ARM_JOINTS, home_arm_positions(args.dataset)[0]))
        client.arm_pub.publish(JointState(name=list(targets), position=list(targets.values())))
        if not client.spin_until(lambda: arm_error(client.joints, targets) < REACHED_RAD, args.timeout):
            log.error(f'arm still {arm_error(client.joints, targets):.3f} rad from home')
            return 1
        log.info('arm at home')
    # A frame received this long after the last change shows the world after it.
    asked = time.monotonic() + args.settle
    if not client.spin_until(lambda: client.frames[-1][0] > asked, args.settle + args.timeout):
        log.error('no camera frame after the scene settled')
        return 1
    save_png(image_to_rgb(client.frames[-1][1]), Path(args.out))
    log.info(f'saved the camera frame to {args.out}')
    return 0


def main(args=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--place', help="a /sim/object string, e.g. 'KNIFE' or 'KNIFE -0.3 0.05 0.2'")
    parser.add_argument('--home', action='store_true', help='move the right hand to the home position first')
    parser.add_argument('--dataset', help='data set whose home pose --home uses (default data/dataset_v1.json)')
    parser.add_argument('--out', default='out/frame.png', help='PNG file to write')
    parser.add_argument('--settle', type=float, default=0.5, help='seconds to wait before the frame')
    parser.add_argument('--timeout', type=float, default=30.0)
    args = sys.argv[1:] if args is None else list(args)
    cut = next((i for i, a in enumerate(args) if a in ('--', '--ros-args')), len(args))
    options = parser.parse_args(args[:cut])  # only ROS arguments may follow, after --ros-args
    rclpy.init(args=[sys.argv[0], *args[cut:]])
    client = SnapshotClient()
    try:
        return run(client, options)
    except KeyboardInterrupt:
        return 130
    finally:
        client.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
