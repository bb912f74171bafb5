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

from . import qos, transport


@contextlib.contextmanager
def client_node(name: str, ros_args=()):
    """A short-lived rclpy node for a command-line client, shut down however it ends.
    ros_args: the command line, whose --ros-args part (remapping, __ns) applies to it."""
    transport.use_graph_profile()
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


def wait_for_subscriber(node: Node, publisher, timeout: float, node_name: str | None = None) -> bool:
    """True once `publisher` is matched with every subscriber the ROS graph knows of on its
    topic (at least one) and, given node_name, with one of that node's. A client that has just
    started may have discovered some nodes and not yet others: a placement published once the
    network's sim/object reader matched, before the bridge's was discovered, was heard by the
    network and not by the bridge. So whoever must hear it is named (place: icub_bridge)."""
    return bool(spin_until(node, lambda: subscribers_matched(node, publisher, node_name), timeout))


def subscribers_matched(node: Node, publisher, node_name: str | None = None) -> bool:
    """Whether `publisher` is matched with every subscriber the graph knows of on its topic (at
    least one) and, given node_name, with one of that node's (wait_for_subscriber's test)."""
    topic = publisher.topic_name
    matched = publisher.get_subscription_count()
    if matched == 0 or matched < node.count_subscribers(topic):
        return False
    return node_name is None or any(info.node_name == node_name
                                    for info in node.get_subscriptions_info_by_topic(topic))


def publish_string(node: Node, topic: str, text: str, timeout: float, publisher=None,
                   node_name: str | None = None) -> None:
    """Publish `text` on `topic` once its subscribers (and node_name's, if given) are matched;
    TimeoutError naming the topic if not."""
    publisher = publisher or node.create_publisher(String, topic, qos.COMMAND)
    if not wait_for_subscriber(node, publisher, timeout, node_name):
        who = f'{node_name} does not subscribe' if node_name else 'nobody subscribes'
        raise TimeoutError(f'{who} to {publisher.topic_name} after {timeout:.0f} s: is the '
                           'graph running (scripts/run_graph.sh) on this ROS_DOMAIN_ID?')
    publisher.publish(String(data=text))
