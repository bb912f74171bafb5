"""Benchmark: start icub_bridge, measure what it publishes for a while, print one JSON line.

    .venv/bin/python scripts/bench_bridge.py [--seconds 10] [--moving] [-- ROS args for the bridge]
--moving keeps the arm sweeping through the camera's view (the slowest frames).
Rates are messages received per second; cpu is the bridge's (and its render worker's) CPU
seconds per wall second, from /proc.
"""
import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Image, JointState

ROOT = Path(__file__).resolve().parents[1]
TICKS = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid):
    total = 0.0
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(stat.parent.name) == pid or int(fields[1]) == pid:
            total += (int(fields[11]) + int(fields[12])) / TICKS
    return total


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--moving', action='store_true')
    options, bridge_args = parser.parse_known_args()
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get('ROS_DOMAIN_ID', str(200 - os.getpid() % 20)))
    os.environ.update(env)
    bridge = subprocess.Popen([str(ROOT / '.venv' / 'bin' / 'icub_bridge'), *bridge_args],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('bench_bridge')
    joints, images, ages = [], [], []

    def on_image(msg):
        images.append(time.monotonic())
        ages.append(time.time() - (msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9))
    stamps = []

    def on_joints(msg):
        joints.append(time.monotonic())
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    node.create_subscription(JointState, '/icub/joint_states', on_joints, qos_profile_sensor_data)
    node.create_subscription(Image, '/icub/camera/image_raw', on_image, qos_profile_sensor_data)
    arm = node.create_publisher(JointState, '/icub/right_arm/command', QoSProfile(depth=10))
    try:
        deadline = time.monotonic() + 60
        while len(images) < 5 and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        joints.clear(), images.clear(), ages.clear(), stamps.clear()
        start, cpu0, sweep = time.monotonic(), cpu_seconds(bridge.pid), 0
        while time.monotonic() - start < options.seconds:
            if options.moving and time.monotonic() - start > sweep:
                pose = [-1.2, 0.4, 0.2, 1.4, 0.0, 0.0, 0.0] if sweep % 2 else [-0.44, 0.75, 0.76, 1.0, -0.8, -0.3, 0.0]
                arm.publish(JointState(name=['r_shoulder_pitch', 'r_shoulder_roll', 'r_shoulder_yaw', 'r_elbow',
                                             'r_wrist_prosup', 'r_wrist_pitch', 'r_wrist_yaw'], position=pose))
                sweep += 1
            rclpy.spin_once(node, timeout_sec=0.01)
        wall = time.monotonic() - start
        cpu = cpu_seconds(bridge.pid) - cpu0
        gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))  # as published
        print(json.dumps({
            'seconds': round(wall, 1), 'moving_arm': options.moving,
            'joint_states_hz': round(len(joints) / wall, 1),
            'joint_states_gap_ms_p99': round(1000 * gaps[int(0.99 * len(gaps))], 1) if gaps else None,
            'joint_states_gap_ms_max': round(1000 * gaps[-1], 1) if gaps else None,
            'image_hz': round(len(images) / wall, 1),
            'image_age_ms_median': round(1000 * sorted(ages)[len(ages) // 2], 1) if ages else None,
            'bridge_cpu_per_wall_s': round(cpu / wall, 2), 'cores': os.cpu_count(),
            'load_avg_1min': os.getloadavg()[0]}))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        bridge.send_signal(signal.SIGINT)
        bridge.wait(10)
    return 0


if __name__ == '__main__':
    sys.exit(main())
