"""The one `main()` every node of the graph uses, in the manner of ros2/demos.

It builds the node, spins it, and shuts down cleanly on Ctrl-C, SIGTERM or an external
shutdown. A node that cannot start (a bad parameter, a missing file) raises StartupError (or
rclpy a ParameterException for a value out of its declared range); that becomes one fatal log
line and exit status 2, never a traceback.

Why not rclpy's own signal handler: on SIGINT it shuts the context down from the signal
handler, while the executor may be between two waits. The next `rclpy.spin` iteration then
fails with `RCLError: failed to initialize wait set: the given context is not valid`, and a
node torn down under a live wait set can crash (SIGSEGV was seen in the detector). A
terminal's Ctrl-C reaches every process of the group, and run_graph.sh sends its own SIGINT
after it, so a second signal during shutdown is the normal case. So rclpy is initialised with
SignalHandlerOptions.NO; SIGINT and SIGTERM only set a flag that the spin loop checks every
SPIN_SLICE_S, and the node is destroyed, then the context shut down, from the main thread
after the executor has stopped waiting. A further signal during that shutdown is ignored.
"""
from __future__ import annotations

import faulthandler
import os
import signal
import sys
from typing import Callable

import rclpy
import rclpy.utilities
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from . import realtime, transport

SPIN_SLICE_S = 0.1  # a stop signal is acted on within this
# A teardown still running after this long is stuck (in DDS, as seen once under load with no
# trace of where): every thread's stack goes to stderr and the process exits 1, so the log says
# where it hung instead of a supervisor's SIGKILL saying nothing.
SHUTDOWN_LIMIT_S = 8.0   # under run_graph.sh's 10 s before its SIGKILL
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
EXECUTOR_VARIABLE = 'ICUB_ROS_EXECUTOR'
EXECUTORS = {'events': EventsExecutor, 'single': SingleThreadedExecutor}


class StartupError(RuntimeError):
    """A node cannot start; the text says why (which parameter or file, and what is wrong)."""


class StopRequest:
    """Set by SIGINT / SIGTERM; the spin loop polls it. Only ever sets a flag: a signal
    handler must not touch rclpy (see the module docstring)."""

    def __init__(self):
        self.signal: int | None = None

    def __bool__(self) -> bool:
        return self.signal is not None

    def install(self) -> None:
        for sig in STOP_SIGNALS:
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, _frame) -> None:
        if self.signal is None:
            self.signal = signum


def _context_invalid(err: Exception) -> bool:
    return 'context is not valid' in str(err) or not rclpy.ok()


def executor_kind(default: str = 'single') -> str:
    """Which executor the node spins in: ICUB_ROS_EXECUTOR when set, else the node's default
    ('single' for the graph's nodes; the viewer asks for 'events', docs/viewer.md).

    'single' is rclpy's SingleThreadedExecutor. 'events' is rclpy's EventsExecutor
    (rclpy.experimental, C++): measured on the idle graph (docs/architecture.md), it cut the
    five processes from 138% to 98% of a core, the network node from 18% to 6%, since the
    SingleThreadedExecutor rebuilds its wait set in Python for every callback. It is not the
    default: with it, the recording round-trip tests (a fresh detector and tracker fed by the
    replay) failed in one of two CI runs. A likely cause, since fixed in those tests (their
    readers were not matched before the replay), is in docs/architecture.md; it has not been
    tried again."""
    kind = os.environ.get(EXECUTOR_VARIABLE) or default
    if kind not in EXECUTORS:
        raise StartupError(f'{EXECUTOR_VARIABLE}={kind!r}: use one of {", ".join(EXECUTORS)}')
    return kind


def spin_until_stopped(node: Node, stop: StopRequest, kind: str = 'single') -> None:
    executor = EXECUTORS[kind]()
    executor.add_node(node)
    try:
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0)


def command_line_refusal(name: str, argv) -> tuple[int, str] | None:
    """(exit status, one line) for a command line the node will not start with: -h/--help (0),
    an argument that is not a ROS argument (2), a ROS argument rcl does not know (2); None to
    start. A node takes ROS arguments only: --ros-args -p NAME:=VALUE, --params-file, -r."""
    usage = (f'usage: {name} [--ros-args [-p NAME:=VALUE] [--params-file FILE] [-r __ns:=/NS] '
             '[--log-level LEVEL]]')
    try:
        plain = rclpy.utilities.remove_ros_args(list(argv))[1:]
    except Exception as err:  # noqa: BLE001 - rcl's parser raises its own kinds
        return 2, f'{name}: unknown ROS argument(s) {err} ({usage})'
    if plain in (['-h'], ['--help']):
        return 0, f'{name}: a node of the graph; its parameters are described (ros2 param describe). {usage}'
    if plain:
        return 2, f'{name}: takes ROS arguments only, not {" ".join(plain)!r} ({usage})'
    return None


def run(node_factory: Callable[[], Node], name: str, args=None, executor: str = 'single',
        realtime_path: bool = False) -> int:
    """rclpy.init, build the node, spin until a stop signal or shutdown; the exit status.
    `executor` is the node's default kind (executor_kind). A node on the control path
    (`realtime_path`) takes real-time priority once built where the machine permits it, unless
    ICUB_ROS_REALTIME_PRIORITY=0 (icub_ros.realtime)."""
    refused = command_line_refusal(name, sys.argv if args is None else args)
    if refused is not None:
        status, text = refused
        print(text, file=sys.stdout if status == 0 else sys.stderr)
        return status
    stop = StopRequest()
    stop.install()  # before the node is built: a Ctrl-C during a slow start is a clean stop too
    transport.use_graph_profile()  # read by Fast DDS when rclpy.init makes the participant
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        try:
            kind = executor_kind(executor)
            priority = realtime.wanted_priority() if realtime_path else 0
            node = node_factory()
        except (StartupError, ParameterException, realtime.PriorityError) as err:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {err}')
            return 2
        if realtime_path:
            # After the build: DDS's threads exist by now, and the render workers the bridge
            # spawned keep their ordinary class.
            node.get_logger().info(realtime.enter_realtime(priority))
        if not stop:
            spin_until_stopped(node, stop, kind)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as err:  # noqa: BLE001 - only the shut-down context is expected here
        from rclpy._rclpy_pybind11 import RCLError
        if not (isinstance(err, RCLError) and _context_invalid(err)):
            raise
    finally:
        # From here on, further signals are ignored: the shutdown below is short and bounded.
        for sig in STOP_SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        faulthandler.dump_traceback_later(SHUTDOWN_LIMIT_S, exit=True)
        if node is not None:
            if stop:
                node.get_logger().info(f'stopping on {signal.Signals(stop.signal).name}')
            node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
    return 0


def main_for(node_factory: Callable[[], Node], name: str, executor: str = 'single',
             realtime_path: bool = False) -> Callable[..., None]:
    """A console-script entry point for `node_factory`, spun in `executor` unless
    ICUB_ROS_EXECUTOR names another; `realtime_path`: see run()."""
    def main(args=None):
        sys.exit(run(node_factory, name, args, executor, realtime_path))
    return main
