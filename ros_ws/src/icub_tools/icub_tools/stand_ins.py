"""What the viewer benchmark can run in the viewer's place (`--on`), to find where its cost lands.

  node               the viewer node alone: no tab, so no pictures subscribed
  camera-subscriber  a bare node that takes the camera and the segmentation and does nothing
  busy-loop          no ROS at all: a loop busy for `--duty` of every 10 ms, in SCHED_IDLE

Each runs as a process of its own (`python -m icub_tools.stand_ins KIND`), stopped by its PID.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

KINDS = ('node', 'camera-subscriber', 'busy-loop')
PERIOD_S = 0.01


def make_idle(pids) -> None:
    """Put every thread of these processes in SCHED_IDLE: they run only on CPU time that no
    other task wants, and a waking task of the graph takes their core at once."""
    for pid in pids:
        try:
            threads = [int(task.name) for task in Path(f'/proc/{pid}/task').iterdir()]
        except OSError:
            continue  # gone meanwhile
        for tid in threads:
            try:
                os.sched_setscheduler(tid, os.SCHED_IDLE, os.sched_param(0))
            except OSError:
                pass  # a thread that ended meanwhile


def busy_loop(duty: float) -> None:
    make_idle([os.getpid()])
    while True:
        start = time.monotonic()
        while time.monotonic() - start < PERIOD_S * duty:
            pass
        time.sleep(PERIOD_S * (1.0 - duty))


def camera_subscriber() -> None:
    import rclpy
    from sensor_msgs.msg import Image

    from icub_ros import qos
    rclpy.init()
    node = rclpy.create_node(f'icub_viewer_bench_pictures_{os.getpid()}')
    for topic in ('icub/camera/image_raw', 'object_detector/segmented'):
        node.create_subscription(Image, topic, lambda message: None, qos.SENSOR_SUBSCRIBER)
    from rclpy.executors import ExternalShutdownException
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


def stop_process(process: subprocess.Popen) -> None:
    """SIGINT (a node's clean shutdown), then SIGKILL after 10 s: by its PID, as started here."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(5)


class StandIn:
    """One stand-in process, started here and stopped by its PID."""

    def __init__(self, kind: str, duty: float, log_dir: Path):
        self.log = open(log_dir / f'stand-in-{kind}-{os.getpid()}.log', 'w')
        if kind == 'node':
            script = Path(sys.executable).with_name('icub_viewer')
            command = [str(script) if script.exists() else 'icub_viewer', '--ros-args', '-p', 'port:=0']
        else:
            command = [sys.executable, '-m', 'icub_tools.stand_ins', kind, str(duty)]
        self.process = subprocess.Popen(command, stdout=self.log, stderr=subprocess.STDOUT)
        time.sleep(3.0)  # DDS discovery and the node's start, outside the measured phase

    def stop(self) -> None:
        stop_process(self.process)
        self.log.close()


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    kind, duty = (args[0] if args else ''), (float(args[1]) if len(args) > 1 else 0.45)
    try:
        if kind == 'busy-loop':
            busy_loop(duty)
        elif kind == 'camera-subscriber':
            camera_subscriber()
        else:
            print(f'stand_ins: unknown kind {kind!r} (one of {", ".join(KINDS[1:])})', file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == '__main__':
    sys.exit(main())
