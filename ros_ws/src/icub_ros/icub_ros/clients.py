"""Two small helpers for short-lived clients of the graph (the bridge's snapshot tool, the
harness's client, icub_graph.client): spin until something arrives, and tell whether a
publisher is matched with every subscriber the graph knows of."""
from __future__ import annotations

import time

import rclpy
from rclpy.node import Node


def spin_until(node: Node, predicate, timeout: float):
    """Spin `node` until `predicate()` is truthy or `timeout` s pass; return its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        rclpy.spin_once(node, timeout_sec=0.05)


def subscribers_matched(node: Node, publisher, node_name: str | None = None) -> bool:
    """Whether `publisher` is matched with every subscriber the graph knows of on its topic (at
    least one) and, given node_name, with one of that node's. A client that has just started may
    have discovered some nodes and not yet others: a placement published once the network's
    sim/object reader matched, before the bridge's was discovered, was heard by the network and
    not by the bridge. So whoever must hear it is named (place: icub_bridge)."""
    topic = publisher.topic_name
    matched = publisher.get_subscription_count()
    if matched == 0 or matched < node.count_subscribers(topic):
        return False
    return node_name is None or any(info.node_name == node_name
                                    for info in node.get_subscriptions_info_by_topic(topic))
