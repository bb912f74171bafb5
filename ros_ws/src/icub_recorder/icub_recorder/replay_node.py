"""icub_replay: publish a recording again with its recorded timing, like `ros2 bag play`.

    icub_replay FILE.mcap [--rate R] [--loop] [--topics T ...]

The whole file is checked before anything is published: a file that is not MCAP, is
corrupt, names a topic it does not have, or lacks a message type gives one error line and
publishes nothing. A file that ends without its footer (a killed recorder) is replayed up to
its last complete chunk, with one warning saying so. Messages go out as their recorded CDR
bytes, with their recorded header stamps, each topic with the reliability and durability
its publisher had.
"""
from __future__ import annotations

import argparse
import sys
import time

from .episode_reader import Episode, EpisodeError
from .schedule import ReplayTiming, parse_offered_qos, pass_length_ns
from .schemas import SchemaError, message_class


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='icub_replay', description=__doc__.split('\n\n')[0])
    parser.add_argument('file', help='the .mcap recording')
    parser.add_argument('--rate', type=float, default=1.0, help='speed factor (2: twice as fast)')
    parser.add_argument('--loop', action='store_true', help='start again at the end, until stopped')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics (default all)')
    parser.add_argument('--wait-for-subscribers', type=float, default=0.0, metavar='S',
                        help='wait up to S seconds until every replayed topic has a subscriber')
    args = parser.parse_args(argv)
    try:
        args.timing = ReplayTiming(args.rate, args.loop)
    except ValueError as err:
        parser.error(str(err))
    return args


def prepare(args):
    """The checked episode, the topics to replay and their message classes; EpisodeError otherwise."""
    episode = Episode.open(args.file)
    topics = episode.check_topics(args.topics)
    try:
        classes = {t: message_class(episode.channels[t].type_name) for t in topics}
    except SchemaError as err:
        raise EpisodeError(f'{episode.path}: {err}') from None
    if not any(episode.counts[t] for t in topics):
        raise EpisodeError(f'{episode.path}: no messages on {", ".join(topics)}')
    return episode, topics, classes


def run(args) -> int:
    try:
        episode, topics, classes = prepare(args)
    except EpisodeError as err:
        print(f'icub_replay: {err}', file=sys.stderr, flush=True)
        return 2
    if not episode.complete:
        print(f'icub_replay: warning: {episode.note}', file=sys.stderr, flush=True)

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init(args=sys.argv)
    node = Node('icub_replay')
    publishers = {}
    for topic in topics:
        reliable, transient = parse_offered_qos(episode.channels[topic].offered_qos)
        publishers[topic] = node.create_publisher(classes[topic], topic, QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE))
    count = sum(episode.counts[t] for t in topics)
    first_ns = min(episode.times[t][0] for t in topics if t in episode.times)
    last_ns = max(episode.times[t][1] for t in topics if t in episode.times)
    span = pass_length_ns(first_ns, last_ns, count)
    published = 0
    try:
        if args.wait_for_subscribers:
            deadline = time.monotonic() + args.wait_for_subscribers
            while time.monotonic() < deadline and not all(p.get_subscription_count() for p in publishers.values()):
                rclpy.spin_once(node, timeout_sec=0.05)
            time.sleep(0.5)  # seen from here does not mean matched on the subscriber's side yet
        node.get_logger().info(f'replaying {count} messages on {len(topics)} topics of {episode.path} '
                               f'({(last_ns - first_ns) * 1e-9:.1f} s at rate {args.rate:g}'
                               f'{", looping" if args.loop else ""})')
        started = time.monotonic()
        pass_index = 0
        while rclpy.ok():
            for message in episode.messages(topics):
                delay = started + args.timing.due(message.log_time_ns, first_ns, pass_index, span) - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if not rclpy.ok():
                    break
                publishers[message.topic].publish(message.data)
                published += 1
            if not args.loop:
                break
            pass_index += 1
        time.sleep(0.2)  # let the last reliable messages leave before the publishers go
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        print(f'icub_replay: published {published} messages', flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv=None) -> int:
    from rclpy.utilities import remove_ros_args
    argv = sys.argv if argv is None else ['icub_replay', *argv]
    return run(parse_args(remove_ros_args(argv)[1:]))


if __name__ == '__main__':
    sys.exit(main())
