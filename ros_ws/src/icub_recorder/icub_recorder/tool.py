"""icub_recording: look into a recording, check it, or make a killed recorder's file whole.

    icub_recording info FILE.mcap       topics, types, counts, duration, metadata
    icub_recording check FILE.mcap      decode every message with the file's own schemas
    icub_recording recover IN OUT       rewrite what IN holds up to its last complete chunk,
                                        with a summary and footer (like `mcap recover`)
Exit status 0, or 2 with one line naming the file and the problem.
"""
from __future__ import annotations

import argparse
import sys

from .episode_reader import Episode, EpisodeError
from .episode_writer import EpisodeWriter, RecordingError


def info(episode: Episode) -> str:
    span = ((episode.end_ns or 0) - (episode.start_ns or 0)) * 1e-9
    lines = [f'{episode.path}: {"complete" if episode.complete else "NOT CLOSED"}, profile {episode.profile!r}, '
             f'{episode.message_count} messages over {span:.2f} s, {episode.size} bytes']
    if episode.note:
        lines.append(f'  note: {episode.note}')
    for topic, channel in sorted(episode.channels.items()):
        count = episode.counts.get(topic, 0)
        rate = f', {count / span:.1f} Hz' if span > 0 and count > 1 else ''
        lines.append(f'  {topic}  {channel.type_name or "(no schema)"}  {count}{rate}'
                     + (f'  PROBLEM: {channel.problem}' if channel.problem else ''))
    for name, values in episode.metadata.items():
        lines.append(f'  metadata {name}: ' + ', '.join(f'{k}={v}' for k, v in values.items()))
    return '\n'.join(lines)


def check(episode: Episode) -> str:
    decoded = 0
    for _message, _value in episode.decoded():
        decoded += 1
    return f'{episode.path}: decoded {decoded} of {episode.message_count} messages with the file\'s schemas'


def recover(episode: Episode, out_path) -> str:
    writer = EpisodeWriter.create(out_path)
    for topic, channel in episode.channels.items():
        if channel.problem:
            raise EpisodeError(f'{episode.path}: {channel.problem}')
        writer.add_channel(topic, channel.type_name, channel.offered_qos, channel.schema_text)
    for message in episode.messages():
        writer.write(message.topic, message.data, message.log_time_ns, message.publish_time_ns, message.sequence)
    metadata = dict(episode.metadata)
    metadata['recovered'] = {'from': str(episode.path), 'complete': str(episode.complete).lower(),
                             'messages': str(writer.message_count)}
    writer.close(metadata)
    return f'{out_path}: {writer.message_count} messages recovered from {episode.path}'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog='icub_recording', description=__doc__.split('\n\n')[0])
    sub = parser.add_subparsers(dest='command', required=True)
    for name in ('info', 'check'):
        sub.add_parser(name).add_argument('file')
    rec = sub.add_parser('recover')
    rec.add_argument('file')
    rec.add_argument('out')
    args = parser.parse_args(argv)
    try:
        episode = Episode.open(args.file)
        if args.command == 'info':
            print(info(episode))
        elif args.command == 'check':
            print(check(episode))
        else:
            print(recover(episode, args.out))
    except (EpisodeError, RecordingError) as err:
        print(f'icub_recording: {err}', file=sys.stderr)
        return 2
    except Exception as err:  # a schema mcap_ros2 cannot parse, a message its schema does not fit
        print(f'icub_recording: {args.file}: cannot decode: {type(err).__name__}: {err}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
