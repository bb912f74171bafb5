"""icub_record: record the graph's topics to MCAP, like `ros2 bag record -s mcap`.

    icub_record [-o FILE.mcap] [TOPIC ...]        all of the graph's topics by default
    icub_record --per-command -o DIR              one file per command, named after it

Messages are taken raw (the CDR bytes as they arrived, never deserialised), each with the
time it was received (log time, the node's clock), the time the publisher sent it and the
publisher's sequence number. A topic is subscribed to once its first publisher is seen, with
that publisher's reliability and durability, as rosbag2 does; the command and latched status
topics are subscribed to at once, so a one-shot command is not missed during discovery.
SIGINT/SIGTERM close the file (summary, footer); a SIGKILL leaves it readable up to the
last chunk (docs/recording.md).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from icub_ros.topics import contract_name, graph_topics

from .episode_writer import RecordingError
from .outcome import OutcomeTracker
from .schemas import SchemaError
from .topics import OfferedQos, not_ready_for, qos_metadata, subscription_qos

DISCOVERY_PERIOD_S = 0.2
# Our readers see a publisher matched before its writer has necessarily matched them back
# (two discovery messages, one each way); this margin is for the writer's side, unseen here.
READY_MARGIN_S = 0.3


def parse_args(argv):
    parser = argparse.ArgumentParser(prog='icub_record', description=__doc__.split('\n\n')[0])
    parser.add_argument('topics', nargs='*', help="topics to record (default: all of the graph's)")
    parser.add_argument('-o', '--output', help='the .mcap file (default out/recordings/<time>.mcap); '
                        'with --per-command, a folder')
    parser.add_argument('--per-command', action='store_true',
                        help='a new file for every command: each ends when its command is done or '
                             'rejected, with the command and its outcome in the metadata')
    parser.add_argument('--commands', type=int, default=0,
                        help='with --per-command: stop after this many commands (0: never)')
    parser.add_argument('--tail', type=float, default=0.5,
                        help='seconds recorded after a command is final (the arm going home)')
    parser.add_argument('--duration', type=float, default=0.0, help='stop after S seconds (0: never)')
    parser.add_argument('--chunk-size', type=int, default=1 << 20, help='bytes per chunk (default 1 MiB)')
    parser.add_argument('--compression', choices=('none', 'lz4', 'zstd'), default='none',
                        help='chunk compression (default none: the camera stream would cost a core)')
    parser.add_argument('--flush-period', type=float, default=1.0,
                        help='close the chunk in progress every S seconds, so a crash loses at most that')
    parser.add_argument('--namespace', default='',
                        help="the graph's namespace (__ns:=/robot1): its topics are recorded there")
    parser.add_argument('--discovery-timeout', type=float, default=5.0,
                        help='seconds to wait for a publisher of a topic that is not one of the graph\'s')
    parser.add_argument('--metadata', action='append', default=[], metavar='KEY=VALUE',
                        help='added to the file\'s "recording" metadata')
    parser.add_argument('--ready-file', help='touched once every stream has a publisher and every publisher '
                        'of every topic is matched by our reader: from then on nothing is missed')
    args = parser.parse_args(argv)
    for item in args.metadata:
        if '=' not in item:
            parser.error(f'--metadata needs KEY=VALUE, got {item!r}')
    if args.commands < 0 or args.chunk_size < 1024 or args.flush_period <= 0:
        parser.error('--commands >= 0, --chunk-size >= 1024 and --flush-period > 0')
    try:
        args.known = graph_topics(args.namespace)
    except ValueError as err:
        parser.error(str(err))
    for topic in args.topics:
        if not topic.startswith('/'):
            parser.error(f'topics are absolute names (/icub/joint_states), got {topic!r}')
    return args


def default_output(per_command: bool) -> Path:
    from icub_sim.lexicon import repo_root
    stamp = time.strftime('%Y%m%d-%H%M%S')
    base = repo_root() / 'out' / 'recordings'
    return base / stamp if per_command else base / f'{stamp}.mcap'


def slug(text: str) -> str:
    return ''.join(c if c.isalnum() else '_' for c in text.strip().upper()).strip('_')[:60] or 'command'


class EpisodeFiles:
    """The file being written, and (with --per-command) the next one after each command."""

    def __init__(self, args):
        self.args = args
        self.index = 0
        self.finished: list[Path] = []
        output = Path(args.output) if args.output else default_output(args.per_command)
        if args.per_command:
            try:
                output.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                from .episode_writer import describe_os_error
                raise RecordingError(describe_os_error(output, err)) from None
        self.output = output
        self.writer = None

    def open(self):
        from .episode_writer import EpisodeWriter
        self.index += 1
        path = (self.output / f'{self.index:02d}.partial.mcap') if self.args.per_command else self.output
        self.writer = EpisodeWriter.create(path, self.args.chunk_size, self.args.compression)
        return self.writer

    def close(self, outcome=None) -> Path | None:
        writer, self.writer = self.writer, None
        if writer is None:
            return None
        metadata = {'recording': {'recorder': 'icub_recorder', 'topics': ' '.join(sorted(writer.channels)),
                                  **dict(item.split('=', 1) for item in self.args.metadata)}}
        if outcome is not None:
            metadata['episode'] = outcome.metadata()
        writer.close(metadata)
        path = writer.path
        if self.args.per_command:
            if outcome is None:  # nothing was commanded in this stretch: not an episode
                path.unlink(missing_ok=True)
                return None
            final = path.with_name(f'{self.index:02d}_{slug(outcome.command)}.mcap')
            path.rename(final)
            path = final
        self.finished.append(path)
        return path


def run(args) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.task import Future

    class RecorderNode(Node):
        def __init__(self, files: EpisodeFiles):
            super().__init__('icub_recorder')
            self.files = files
            self.writer = files.open()
            self.started_wall_ns = time.time_ns()
            self.wanted = {t: args.known.get(t) for t in (args.topics or args.known)}
            self.subscribed: dict[str, tuple[str, str]] = {}   # topic -> (type, offered QoS YAML)
            self.subscriptions_by_topic = {}
            self.tracker = OutcomeTracker()
            self.final_at = None
            self.commands_done = 0
            self.error: str | None = None
            # Set when the recording should end: one executor spin until then, not a loop
            # of spin_once calls, whose per-call cost would hold the 100 Hz stream back.
            self.stopped = Future()
            self.ready_since = None
            self.announced_ready = False
            self.warned_not_ready = False
            self._discover()
            self.create_timer(DISCOVERY_PERIOD_S, self._discover)
            self.create_timer(args.flush_period, self._flush)
            self.create_timer(0.05, self._check_episode)

        # --- subscriptions ---------------------------------------------------------
        def _discover(self):
            graph_types = dict(self.get_topic_names_and_types())
            for topic, type_name in self.wanted.items():
                if topic in self.subscribed:
                    continue
                discovered = graph_types.get(topic)
                if discovered:
                    if type_name and discovered[0] != type_name:
                        self.get_logger().warning(f'{topic} is published as {discovered[0]}, '
                                                  f'not {type_name}: recording {discovered[0]}')
                    type_name = discovered[0]
                if not type_name:
                    continue
                offered = [OfferedQos(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                                      p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)
                           for p in self.get_publishers_info_by_topic(topic)]
                qos = subscription_qos(topic, offered, args.namespace)
                if qos is not None:
                    self._subscribe(topic, type_name, qos, offered)
            missing = [t for t in self.wanted if t not in self.subscribed and t not in args.known]
            waited = (time.time_ns() - self.started_wall_ns) * 1e-9
            if missing and waited > args.discovery_timeout:
                self.fail(f'unknown topic {missing[0]}: not one of the graph\'s topics and no publisher '
                          f'of it appeared within {args.discovery_timeout:g} s')
            if args.ready_file and not self.announced_ready:
                self._announce_when_matched(waited)

        def _announce_when_matched(self, waited: float):
            waiting = self._not_ready()
            if waiting:
                self.ready_since = None  # (again) a publisher to wait for
                if waited > args.discovery_timeout and not self.warned_not_ready:
                    self.warned_not_ready = True
                    self.get_logger().warning(f'not ready after {waited:.0f} s: '
                                              + '; '.join(f'{t}: {why}' for t, why in waiting.items()))
                return
            if self.ready_since is None:
                self.ready_since = time.monotonic()
            elif time.monotonic() - self.ready_since >= READY_MARGIN_S:
                Path(args.ready_file).touch()
                self.announced_ready = True
                self.get_logger().info(f'ready: every publisher of the {len(self.subscribed)} recorded topics '
                                       'is matched')

        def _not_ready(self) -> dict[str, str]:
            """The wanted topics whose messages would still be lost, each with why."""
            waiting = {}
            for topic in self.wanted:
                subscription = self.subscriptions_by_topic.get(topic)
                matched = None if subscription is None else subscription.get_publisher_count()
                why = not_ready_for(topic, self.count_publishers(topic), matched, args.namespace)
                if why:
                    waiting[topic] = why
            return waiting

        def _subscribe(self, topic, type_name, qos, offered):
            from .schemas import message_class
            try:
                msg_class = message_class(type_name)
                yaml = qos_metadata(offered)
                self.writer.add_channel(topic, type_name, yaml)
            except (SchemaError, RecordingError) as err:
                self.fail(str(err))
                return
            profile = QoSProfile(
                history=HistoryPolicy.KEEP_LAST, depth=qos.depth,
                reliability=ReliabilityPolicy.RELIABLE if qos.reliable else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if qos.transient_local else DurabilityPolicy.VOLATILE)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                msg_class, topic, lambda data, info, t=topic: self._on_message(t, data, info), profile, raw=True)
            self.subscribed[topic] = (type_name, yaml)
            self.get_logger().info(f'recording {topic} ({type_name}, '
                                   f'{"reliable" if qos.reliable else "best effort"}'
                                   f'{", transient local" if qos.transient_local else ""})')

        # --- messages --------------------------------------------------------------
        def _on_message(self, topic, data, info):
            if self.writer is None or self.error:
                return
            log_time = self.get_clock().now().nanoseconds
            publish_time = int(info.get('source_timestamp', 0) or log_time)
            try:
                self.writer.write(topic, data, log_time, publish_time,
                                  int(info.get('publication_sequence_number', 0) or 0))
            except RecordingError as err:
                self.fail(str(err))
                return
            if contract_name(topic, args.namespace) == '/grounding/status' and publish_time >= self.started_wall_ns:
                self._on_status(data)

        def _on_status(self, data):
            from rclpy.serialization import deserialize_message
            from std_msgs.msg import String
            outcome = self.tracker.feed(deserialize_message(data, String).data)
            if outcome is not None:
                self.get_logger().info(f'{outcome.command!r}: {outcome.state}')
                self.final_at = time.monotonic()

        def _check_episode(self):
            if args.duration and (time.time_ns() - self.started_wall_ns) * 1e-9 >= args.duration:
                self.stop()
            if self.final_at is None or time.monotonic() - self.final_at < args.tail:
                return
            outcome, self.final_at = self.tracker.current, None
            self.commands_done += 1
            if args.per_command:
                self._rotate(outcome)
            if args.commands and self.commands_done >= args.commands:
                self.stop()

        def _rotate(self, outcome):
            try:
                path = self.files.close(outcome)
                print(f'icub_record: wrote {path} ({outcome.command!r}: {outcome.state})', flush=True)
                self.tracker.reset()
                self.writer = self.files.open()
                for topic, (type_name, yaml) in self.subscribed.items():
                    self.writer.add_channel(topic, type_name, yaml)
            except (RecordingError, SchemaError) as err:
                self.fail(str(err))

        def _flush(self):
            if self.writer is not None and not self.error:
                try:
                    self.writer.flush()
                except RecordingError as err:
                    self.fail(str(err))

        def fail(self, text):
            if not self.error:
                self.error = text
                self.get_logger().fatal(text)
            self.stop()

        def stop(self):
            if not self.stopped.done():
                self.stopped.set_result(True)

    rclpy.init(args=sys.argv)
    node = None
    try:
        files = EpisodeFiles(args)
        node = RecorderNode(files)
        signal.signal(signal.SIGTERM, lambda _signum, _frame: node.stop())
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin_until_future_complete(node.stopped)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RecordingError, SchemaError) as err:
        rclpy.logging.get_logger('icub_recorder').fatal(str(err))
        rclpy.try_shutdown()
        return 1
    status = 0
    if node is not None:
        status = 1 if node.error else 0
        status = max(status, finish(node))
        node.destroy_node()
    rclpy.try_shutdown()
    return status


def finish(node) -> int:
    """Close the file in progress (a command still executing is recorded without an outcome)."""
    writer = node.writer
    if writer is None or writer.closed:
        return 0
    counts = {topic: channel.count for topic, channel in writer.channels.items()}
    outcome = node.tracker.current if node.tracker.current and node.tracker.current.final else None
    try:
        path = node.files.close(outcome)
    except RecordingError as err:
        print(f'icub_record: {err}', file=sys.stderr, flush=True)
        return 1
    if path is not None:
        print(f'icub_record: wrote {path}: {sum(counts.values())} messages ('
              + ', '.join(f'{t} {n}' for t, n in sorted(counts.items()) if n) + ')', flush=True)
    return 0


def main(argv=None) -> int:
    from rclpy.utilities import remove_ros_args
    argv = sys.argv if argv is None else ['icub_record', *argv]
    args = parse_args(remove_ros_args(argv)[1:])
    return run(args)


if __name__ == '__main__':
    sys.exit(main())
