"""The one `main()` every node of the graph uses, in the manner of ros2/demos.

It builds the node, spins it, and shuts down cleanly on Ctrl-C or an external shutdown. A
node that cannot start (a bad parameter, a missing file) raises StartupError (or rclpy a
ParameterException for a value out of its declared range); that becomes
one fatal log line and exit status 2, never a traceback.
"""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class StartupError(RuntimeError):
    """A node cannot start; the text says why (which parameter or file, and what is wrong)."""


def run(node_factory: Callable[[], Node], name: str, args=None) -> int:
    """rclpy.init, build the node, spin until shutdown; returns the exit status."""
    rclpy.init(args=args)
    node = None
    try:
        try:
            node = node_factory()
        except (StartupError, ParameterException) as err:
            rclpy.logging.get_logger(name).fatal(f'cannot start: {err}')
            return 2
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main_for(node_factory: Callable[[], Node], name: str) -> Callable[..., None]:
    """A console-script entry point for `node_factory`."""
    def main(args=None):
        sys.exit(run(node_factory, name, args))
    return main
