"""Small helpers for the graph's command-line clients and tests (say, place, demo, benches).

A client is a short-lived node that publishes a string once a subscriber is there (so it
is not published into the void) and spins until something it waits for has arrived.
"""
from __future__ import annotations

import contextlib
import time

import rclpy
from rclpy.node import Node
from std_msgs.msg import String

from . import qos


@contextlib.contextmanager
def client_node(name: str, ros_args=()):
    """A short-lived rclpy node for a command-line client, shut down however it ends.
    ros_args: the command line, whose --ros-args part (remapping, __ns) applies to it."""
    rclpy.init(args=[name, *ros_args])
    node = Node(name)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def spin_until(node: Node, predicate, timeout: float):
    """Spin `node` until `predicate()` is truthy or `timeout` s pass; return its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        rclpy.spin_once(node, timeout_sec=0.05)


def wait_for_subscriber(node: Node, publisher, timeout: float) -> bool:
    return bool(spin_until(node, lambda: publisher.get_subscription_count() > 0, timeout))


def publish_string(node: Node, topic: str, text: str, timeout: float, publisher=None) -> None:
    """Publish `text` on `topic` once someone subscribes; TimeoutError naming the topic if not."""
    publisher = publisher or node.create_publisher(String, topic, qos.COMMAND)
    if not wait_for_subscriber(node, publisher, timeout):
        raise TimeoutError(f'nobody subscribes to {publisher.topic_name} after {timeout:.0f} s: is the '
                           'graph running (scripts/run_graph.sh) on this ROS_DOMAIN_ID?')
    publisher.publish(String(data=text))
