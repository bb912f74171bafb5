"""How a recorder subscribes to the graph's topics (their list: icub_ros.topics).

Pure: QoS is described here as plain values and turned into rclpy profiles by the nodes, so
the choice is tested without a graph.
"""
from __future__ import annotations

from dataclasses import dataclass

from icub_ros.topics import contract_name

# Published once by a short-lived client (say.sh, place.sh, the demo) or by a node reacting
# to one: the recorder subscribes to these at start, reliable, so that a command sent right
# after a publisher appears is not missed while discovery runs.
EVENT_TOPICS = ('/grounding/command', '/sim/object', '/icub/right_arm/command', '/icub/head/command',
                '/icub/right_hand/grasp', '/grounding/words')
# Latched (transient local) by their publishers: a late recorder still gets the last values.
LATCHED_TOPICS = ('/grounding/status', '/object_detector/status', '/object_detector/features')
# The only topics no node of the graph publishes (clients do: say.sh, place.sh, the demo, the
# viewer): the ones a recorder may be ready without a publisher of. Every other topic has a
# writer for as long as its node runs, and until the recorder has found it, what it sends is lost.
CLIENT_TOPICS = ('/grounding/command', '/sim/object')

# The camera topics a replay into a fresh detector needs (it reads the neck joints too).
CAMERA_TOPICS = ('/icub/camera/image_raw', '/icub/camera/camera_info', '/icub/joint_states')


@dataclass(frozen=True)
class SubscriptionQos:
    reliable: bool
    transient_local: bool
    depth: int = 100  # deep: a burst (a chunk written, a slow disk) must not drop messages


@dataclass(frozen=True)
class OfferedQos:
    """What one publisher offers, as the graph reports it."""
    reliable: bool
    transient_local: bool


def subscription_qos(topic: str, offered: list[OfferedQos], namespace: str = '') -> SubscriptionQos | None:
    """The QoS to record `topic` with, rosbag2's rule: reliable only if every publisher is
    (a reliable reader cannot match a best-effort writer), transient local only if every
    publisher is. None when the publishers are not known yet and the topic needs them."""
    topic = contract_name(topic, namespace)
    if topic in EVENT_TOPICS and not offered:
        return SubscriptionQos(reliable=True, transient_local=False)
    if topic in LATCHED_TOPICS and not offered:
        return SubscriptionQos(reliable=True, transient_local=True)
    if not offered:
        return None
    return SubscriptionQos(reliable=all(q.reliable for q in offered),
                           transient_local=all(q.transient_local for q in offered))


def not_ready_for(topic: str, publishers: int, matched: int | None, namespace: str = '') -> str | None:
    """Why a recorder would still lose messages of `topic` (None: it would not).

    `publishers`: how many the graph has discovered; `matched`: how many of them our reader
    has matched (None: no reader yet). Every topic a node of the graph publishes needs that
    publisher found first, events and latched ones too: the recorder subscribes to the events
    at start, but a writer it has not discovered sends to nobody (a CI run lost the tracker's
    first three gaze shifts so), and a latched writer keeps only its last few values. Only a
    client's topic (a command nobody sent yet) may have none."""
    if matched is None and publishers:
        return 'not subscribed yet'
    if publishers and matched < publishers:
        return f'{matched} of its {publishers} publishers matched'
    if not publishers and contract_name(topic, namespace) not in CLIENT_TOPICS:
        return 'no publisher found yet'
    return None


def qos_metadata(offered: list[OfferedQos], depth: int = 10) -> str:
    """The channel's `offered_qos_profiles`, in the YAML rosbag2 writes, so `ros2 bag play`
    republishes each topic with its original QoS."""
    entries = []
    for q in offered:
        entries.append(
            f'- history: keep_last\n  depth: {depth}\n'
            f'  reliability: {"reliable" if q.reliable else "best_effort"}\n'
            f'  durability: {"transient_local" if q.transient_local else "volatile"}\n'
            '  deadline:\n    sec: 9223372036\n    nsec: 854775807\n'
            '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n'
            '  liveliness: automatic\n'
            '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
            '  avoid_ros_namespace_conventions: false')
    return '\n'.join(entries) if entries else ''
