"""Benchmark: the bridge's camera and joint-state rates per renderer, baseline in the same run.

    .venv/bin/python scripts/bench_bridge.py [--seconds 10] [--repeats 2] [--camera-rate 30]
        [--candidates tiny:1,tiny:2,egl:1,egl:2] [--moving] [-- ROS args for every bridge]

Each candidate is RENDERER:WORKERS (the renderer 'tiny' or 'egl', the number of render worker
processes). For every repeat, every candidate in turn starts its own icub_bridge asking for
--camera-rate frames per second, and what it publishes is counted for --seconds; candidates
are interleaved so that a change in the machine's load hits them alike. The first candidate
is the baseline (the TinyRenderer with one worker, the bridge before its render workers). It also
times single frames of each renderer in a render worker ("frame time", the arm in view).
Prints one JSON line: per candidate the rates of every repeat with their min and median, the
1-minute load average around each run, and the ratios to the baseline.

Rates are messages received per second by a reliable subscriber with a deep queue (so they
are what the bridge published, not what this process kept up with); cpu is the bridge's (and its render workers') CPU
seconds per wall second, from /proc. The bridge starts with the forearm and hand in the
camera's view (ARM_IN_VIEW) and the arm stays there; --moving sweeps it through the view.
"""
import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TICKS = os.sysconf('SC_CLK_TCK')
ARM_JOINTS = ['r_shoulder_pitch', 'r_shoulder_roll', 'r_shoulder_yaw', 'r_elbow',
              'r_wrist_prosup', 'r_wrist_pitch', 'r_wrist_yaw']
SWEEP = ([-1.2, 0.4, 0.2, 1.4, 0.0, 0.0, 0.0], [-0.44, 0.75, 0.76, 1.0, -0.8, -0.3, 0.0])
# The forearm and hand over the table's edge, in the camera's view: the bridge starts there.
ARM_IN_VIEW = [-0.6, 0.5, 0.5, 1.5, 0.0, 0.0, 0.0]
WARMUP_FRAMES = 5
START_TIMEOUT_S = 90.0


def parse_candidates(text):
    candidates = []
    for item in text.split(','):
        renderer, _, workers = item.strip().partition(':')
        if renderer not in ('tiny', 'egl') or not workers.isdigit() or not 1 <= int(workers) <= 4:
            raise argparse.ArgumentTypeError(f'bad candidate {item!r}: RENDERER:WORKERS, renderer '
                                             'tiny or egl, 1 to 4 workers')
        candidates.append((renderer, int(workers)))
    return candidates


def label(candidate):
    return f'{candidate[0]} x{candidate[1]}'


def processes():
    """pid -> (ppid, utime + stime in s) of every process."""
    table = {}
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        table[int(stat.parent.name)] = (int(fields[1]), (int(fields[11]) + int(fields[12])) / TICKS)
    return table


def cpu_seconds(pid):
    return sum(cpu for p, (ppid, cpu) in processes().items() if p == pid or ppid == pid)


def render_workers(pid):
    """The bridge's render workers and whether each has the EGL plugin mapped."""
    workers = []
    for child, (ppid, _) in processes().items():
        if ppid != pid:
            continue
        try:
            cmdline = Path(f'/proc/{child}/cmdline').read_bytes()
            maps = Path(f'/proc/{child}/maps').read_text()
        except OSError:
            continue
        if b'spawn_main' in cmdline:
            workers.append('eglRenderer' in maps)
    return workers


def serve_bridge(renderer, workers, ros_args):
    """Run icub_bridge with this renderer and worker count (the --serve mode of this script):
    both are the node's ROS parameters, given on ros_args; main() checks which renderer ran."""
    from icub_bridge import node
    node.main(['icub_bridge', *ros_args])


def frame_times(renderer, frames):
    """ms per frame of one render worker drawing the arm in view and a tool."""
    from icub_sim.render_process import RenderPool, RenderSettings
    from icub_sim.robot import ARM_JOINTS as JOINTS
    from icub_sim.world import World
    world = World.create()
    try:
        world.robot.reset(dict(zip(JOINTS, ARM_IN_VIEW)))
        world.place_tool('KNIFE')
        with RenderPool(RenderSettings(renderer=renderer)) as pool:
            pool.wait_ready()
            snapshot = world.snapshot()
            pool.render(snapshot)
            worker = pool.workers[0]._process.pid
            times, cpu0 = [], processes()[worker][1]
            for _ in range(frames):
                start = time.perf_counter()
                pool.render(snapshot)
                times.append(1000 * (time.perf_counter() - start))
            cpu = processes()[worker][1] - cpu0
    finally:
        world.close()
    # Wall time depends on the machine's load; the worker's CPU time per frame much less so.
    return {'min': round(min(times), 1), 'median': round(statistics.median(times), 1),
            'cpu_ms_per_frame': round(1000 * cpu / frames, 1)}


def bridge_cpu_budget(samples=200):
    """CPU ms the bridge process spends, per unit, on what it does besides rendering.

    Wall time on a loaded machine says little; CPU time per unit is what the cores must
    supply: physics per simulated second, one joint-state message, one image (+ info) message
    built and published over DDS with nobody subscribed (the serialising and handing over).
    """
    import numpy as np
    from rclpy.node import Node
    from sensor_msgs.msg import CameraInfo, Image, JointState

    from icub_bridge.conversion import joint_state_msg
    from icub_ros.images import camera_info_msg, image_msg
    from icub_sim.world import World
    world = World.create()
    try:
        world.run_for(0.1)
        start = time.process_time()
        world.run_for(1.0)
        physics = time.process_time() - start
    finally:
        world.close()
    node = Node('bench_bridge_budget')
    try:
        joints = node.create_publisher(JointState, 'bench_budget/joint_states', 10)
        images = node.create_publisher(Image, 'bench_budget/image_raw', 10)
        infos = node.create_publisher(CameraInfo, 'bench_budget/camera_info', 10)
        rgb = np.zeros((240, 320, 3), np.uint8)
        names, values = [f'j{k}' for k in range(13)], [0.0] * 13
        intrinsics = __import__('icub_sim.camera', fromlist=['CameraIntrinsics']).CameraIntrinsics()
        stamp = node.get_clock().now().to_msg()
        start = time.process_time()
        for _ in range(samples):
            joints.publish(joint_state_msg(names, values, values, stamp))
        joint = (time.process_time() - start) / samples
        start = time.process_time()
        for _ in range(samples // 4):
            images.publish(image_msg(rgb, stamp, 'head_camera_optical'))
            infos.publish(camera_info_msg(intrinsics, stamp, 'head_camera_optical'))
        image = (time.process_time() - start) / (samples // 4)
    finally:
        node.destroy_node()
    return {'physics_ms_per_sim_s': round(1000 * physics, 1), 'joint_state_ms_per_msg': round(1000 * joint, 3),
            'image_ms_per_msg': round(1000 * image, 3)}


def cores_needed(frame_ms, budget, camera_hz, joint_hz=100.0):
    """Cores the bridge and its workers need for camera_hz frames and joint_hz joint states."""
    bridge = (budget['physics_ms_per_sim_s'] + joint_hz * budget['joint_state_ms_per_msg']
              + camera_hz * budget['image_ms_per_msg']) / 1000
    return {name: round(bridge + camera_hz * t['cpu_ms_per_frame'] / 1000, 2) for name, t in frame_ms.items()}


def measure(candidate, options, bridge_args):
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import Image, JointState

    renderer, workers = candidate
    args = [sys.executable, str(Path(__file__).resolve()), '--serve', renderer, str(workers),
            '--ros-args', '-p', f'camera_rate:={options.camera_rate}', '-p', f'renderer:={renderer}',
            '-p', f'render_workers:={workers}', '-p', f'start_arm:={ARM_IN_VIEW}', *bridge_args]
    bridge = subprocess.Popen(args, env=os.environ, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = Node('bench_bridge')
    joints, images, ages, stamps = [], [], [], []

    def on_image(msg):
        images.append(time.monotonic())
        ages.append(time.time() - (msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9))

    def on_joints(msg):
        joints.append(time.monotonic())
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
    # Reliable with deep queues (the bridge publishes reliable): what the bridge published is
    # counted, even when this process, on a loaded machine, takes a while to read it.
    node.create_subscription(JointState, '/icub/joint_states', on_joints, QoSProfile(depth=500))
    node.create_subscription(Image, '/icub/camera/image_raw', on_image, QoSProfile(depth=60))
    arm = node.create_publisher(JointState, '/icub/right_arm/command', QoSProfile(depth=10))
    try:
        deadline = time.monotonic() + START_TIMEOUT_S
        while len(images) < WARMUP_FRAMES and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if len(images) < WARMUP_FRAMES:
            raise RuntimeError(f'{label(candidate)}: no camera frames within {START_TIMEOUT_S:.0f} s')
        seen = render_workers(bridge.pid)
        if len(seen) != workers or any(seen) != (renderer == 'egl'):
            raise RuntimeError(f'{label(candidate)} asked for, but the bridge runs {len(seen)} workers '
                               f'with EGL {seen}')
        load_before = os.getloadavg()[0]
        joints.clear(), images.clear(), ages.clear(), stamps.clear()
        start, cpu0, sweep = time.monotonic(), cpu_seconds(bridge.pid), 0
        while time.monotonic() - start < options.seconds:
            if options.moving and time.monotonic() - start > sweep:
                arm.publish(JointState(name=ARM_JOINTS, position=SWEEP[sweep % 2]))
                sweep += 1
            rclpy.spin_once(node, timeout_sec=0.005)
        wall = time.monotonic() - start
        cpu = cpu_seconds(bridge.pid) - cpu0
    finally:
        node.destroy_node()
        bridge.send_signal(signal.SIGINT)
        try:
            bridge.wait(15)
        except subprocess.TimeoutExpired:
            bridge.kill()
            bridge.wait()
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:]))  # as published
    return {
        'image_hz': round(len(images) / wall, 1),
        'joint_states_hz': round(len(joints) / wall, 1),
        'joint_states_gap_ms_p99': round(1000 * gaps[int(0.99 * len(gaps))], 1) if gaps else None,
        'joint_states_gap_ms_max': round(1000 * gaps[-1], 1) if gaps else None,
        'image_age_ms_median': round(1000 * statistics.median(ages), 1) if ages else None,
        'bridge_cpu_per_wall_s': round(cpu / wall, 2),
        'load_avg_1min': round((load_before + os.getloadavg()[0]) / 2, 2),
    }


def summary(runs):
    out = {}
    for key in ('image_hz', 'joint_states_hz', 'joint_states_gap_ms_p99', 'joint_states_gap_ms_max',
                'image_age_ms_median', 'bridge_cpu_per_wall_s', 'load_avg_1min'):
        values = [run[key] for run in runs if run[key] is not None]
        out[key] = values
        if key in ('image_hz', 'joint_states_hz') and values:
            out[key + '_min'] = min(values)
            out[key + '_median'] = round(statistics.median(values), 1)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='measured seconds per run')
    parser.add_argument('--repeats', type=int, default=2, help='runs per candidate, interleaved')
    parser.add_argument('--camera-rate', type=float, default=30.0, help='Hz asked of every bridge')
    parser.add_argument('--candidates', type=parse_candidates, default=parse_candidates('tiny:1,tiny:2,egl:1,egl:2'),
                        help='RENDERER:WORKERS,... the first is the baseline')
    parser.add_argument('--frames', type=int, default=30, help='frames timed per renderer (0: skip)')
    parser.add_argument('--moving', action='store_true', help='sweep the arm through the view')
    parser.add_argument('--serve', nargs=2, metavar=('RENDERER', 'WORKERS'), help=argparse.SUPPRESS)
    argv = sys.argv[1:]  # the bridges' own ROS arguments follow --ros-args; nothing unknown before it
    cut = next((i for i, a in enumerate(argv) if a in ('--', '--ros-args')), len(argv))
    options, bridge_args = parser.parse_args(argv[:cut]), argv[cut:]
    if options.serve:
        return serve_bridge(options.serve[0], int(options.serve[1]), bridge_args)
    bridge_args = [a for a in bridge_args if a not in ('--', '--ros-args')]
    os.environ.setdefault('ROS_DOMAIN_ID', str(200 - os.getpid() % 20))
    import rclpy

    load_start = os.getloadavg()[0]
    renderers = sorted({renderer for renderer, _ in options.candidates})
    frame_ms = {}
    if options.frames:
        for renderer in renderers:
            print(f'bench_bridge: timing {options.frames} {renderer} frames', file=sys.stderr)
            frame_ms[renderer] = frame_times(renderer, options.frames)
        if 'egl' in renderers:  # llvmpipe's default (a thread per core) against one thread
            saved = os.environ.get('LP_NUM_THREADS')
            os.environ['LP_NUM_THREADS'] = '1'
            try:
                frame_ms['egl, llvmpipe 1 thread'] = frame_times('egl', options.frames)
            finally:
                os.environ.pop('LP_NUM_THREADS')
                if saved is not None:
                    os.environ['LP_NUM_THREADS'] = saved
    rclpy.init()
    budget = bridge_cpu_budget()
    runs = {label(c): [] for c in options.candidates}
    try:
        for repeat in range(options.repeats):
            for candidate in options.candidates:
                print(f'bench_bridge: run {repeat + 1}/{options.repeats}, {label(candidate)}', file=sys.stderr)
                run = measure(candidate, options, bridge_args)
                runs[label(candidate)].append(run)
                print(f'bench_bridge:   camera {run["image_hz"]} Hz, joint states {run["joint_states_hz"]} Hz, '
                      f'load {run["load_avg_1min"]}', file=sys.stderr)
    finally:
        rclpy.try_shutdown()
    results = {name: summary(r) for name, r in runs.items()}
    baseline = label(options.candidates[0])
    base = results[baseline]
    for name, result in results.items():
        for key in ('image_hz_median', 'joint_states_hz_median'):
            if base.get(key):
                result[key.replace('_median', '_ratio_to_baseline')] = round(result[key] / base[key], 2)
    print(json.dumps({
        'camera_rate_asked': options.camera_rate, 'seconds': options.seconds, 'repeats': options.repeats,
        'moving_arm': options.moving, 'image_size': [320, 240], 'baseline': baseline,
        'frame_ms': frame_ms, 'bridge_cpu_ms': budget,
        'cores_needed_at_camera_rate': cores_needed(frame_ms, budget, options.camera_rate) if frame_ms else None,
        'candidates': results,
        'load_avg_1min_start': round(load_start, 2), 'load_avg_1min_end': round(os.getloadavg()[0], 2),
        'cores': os.cpu_count()}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
