"""Reads a recording back: checks the whole file first, then streams its messages. Pure.

`Episode.open(path)` walks every record once. A file that ends without its footer (the
recorder was killed, or the copy was cut short) is readable up to the last complete chunk:
`complete` is False and `note` says so. Anything else that is wrong (not MCAP, a record
that does not parse, a chunk whose CRC fails, a message on a channel never declared) raises
EpisodeError with the file, the byte offset and the problem: nothing is half-read.
"""
from __future__ import annotations

import io
import struct
from dataclasses import dataclass, field
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel as McapChannel
from mcap.records import Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk

MAGIC = b'\x89MCAP0\r\n'
RECORD_PREFIX = 9  # opcode (1 byte) + length (8 bytes)


class EpisodeError(ValueError):
    """A recording that cannot be used; the text names the file and the problem."""


@dataclass(frozen=True)
class RecordedChannel:
    topic: str
    type_name: str          # the schema name, 'sensor_msgs/msg/Image'
    schema_encoding: str    # 'ros2msg' when the file is usable
    schema_text: str
    message_encoding: str   # 'cdr'
    offered_qos: str        # rosbag2's offered_qos_profiles YAML, '' if none

    @property
    def problem(self) -> str | None:
        """Why these messages cannot be republished or decoded, or None."""
        if not self.type_name:
            return f'channel {self.topic} has no schema (schema id 0): its message type is unknown'
        if self.schema_encoding != 'ros2msg' or not self.schema_text.strip():
            return (f'channel {self.topic} has a schema of encoding {self.schema_encoding!r}'
                    f'{" and no text" if not self.schema_text.strip() else ""} (need ros2msg)')
        if self.message_encoding != 'cdr':
            return f'channel {self.topic} holds {self.message_encoding!r} messages (need cdr)'
        return None


@dataclass(frozen=True)
class RecordedMessage:
    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


@dataclass
class Episode:
    path: Path
    profile: str = ''
    complete: bool = False
    note: str | None = None
    channels: dict[str, RecordedChannel] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    times: dict[str, tuple[int, int]] = field(default_factory=dict)   # topic -> first, last log time
    start_ns: int | None = None
    end_ns: int | None = None
    readable_bytes: int = 0
    size: int = 0
    _data_records: list = field(default_factory=list, repr=False)   # (offset, opcode, length)
    _channel_topic: dict[int, str] = field(default_factory=dict, repr=False)

    # --- opening ---------------------------------------------------------------------
    @classmethod
    def open(cls, path) -> 'Episode':
        episode = cls(Path(path))
        try:
            with open(episode.path, 'rb') as stream:
                episode._scan(stream)
        except OSError as err:
            raise EpisodeError(f'{episode.path}: cannot read: {err.strerror or err}') from None
        return episode

    def _fail(self, offset: int, problem: str):
        raise EpisodeError(f'{self.path}: corrupt at byte {offset}: {problem}')

    def _scan(self, stream) -> None:
        stream.seek(0, io.SEEK_END)
        self.size = stream.tell()
        stream.seek(0)
        if self.size == 0:
            raise EpisodeError(f'{self.path}: empty file, not an MCAP recording')
        if stream.read(len(MAGIC)) != MAGIC:
            raise EpisodeError(f'{self.path}: not an MCAP file (it does not start with the MCAP magic)')
        schemas: dict[int, Schema] = {}
        offset = len(MAGIC)
        in_summary = False
        first = True
        while True:
            if offset + RECORD_PREFIX > self.size:
                self._truncated(offset)
                return
            stream.seek(offset)
            opcode, length = struct.unpack('<BQ', stream.read(RECORD_PREFIX))
            end = offset + RECORD_PREFIX + length
            if end > self.size:
                self._truncated(offset)
                return
            if first and opcode != Opcode.HEADER:
                self._fail(offset, f'the first record is opcode {opcode:#x}, not a header')
            content = stream.read(length)
            try:
                record_stream = ReadDataStream(io.BytesIO(content))
                if opcode == Opcode.HEADER:
                    self.profile = Header.read(record_stream).profile
                elif opcode == Opcode.FOOTER:
                    stream.seek(end)
                    if stream.read(len(MAGIC)) != MAGIC:
                        self._fail(end, 'the footer is not followed by the closing MCAP magic')
                    self.complete = True
                    self.readable_bytes = self.size
                    return
                elif opcode == Opcode.DATA_END:
                    in_summary = True
                elif in_summary:
                    pass  # the summary repeats what the data section holds; it is not needed
                elif opcode == Opcode.CHUNK:
                    self._read_chunk(Chunk.read(record_stream), offset, schemas)
                    self._data_records.append((offset, opcode, length))
                elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE):
                    self._read_plain(opcode, record_stream, length, offset, schemas)
                    if opcode == Opcode.MESSAGE:
                        self._data_records.append((offset, opcode, length))
                elif opcode == Opcode.METADATA:
                    metadata = Metadata.read(record_stream)
                    self.metadata[metadata.name] = dict(metadata.metadata)
            except EpisodeError:
                raise
            except Exception as err:  # struct.error, EndOfFile, CRC, decompression, UTF-8 ...
                self._fail(offset, f'record opcode {opcode:#x} of {length} bytes does not parse '
                                   f'({type(err).__name__}: {err})')
            first = False
            offset = end
            self.readable_bytes = offset

    def _truncated(self, offset: int) -> None:
        if offset <= len(MAGIC):
            raise EpisodeError(f'{self.path}: truncated: the file ends inside its MCAP header')
        self.note = (f'{self.path}: ends without a footer after {self.size} bytes (the recording was '
                     f'not closed: the recorder was killed or the file was cut short); readable up to '
                     f'the last complete chunk, byte {offset}: {sum(self.counts.values())} messages')

    def _read_chunk(self, chunk: Chunk, offset: int, schemas) -> None:
        try:
            records = breakup_chunk(chunk, validate_crc=True)
        except Exception as err:
            self._fail(offset, f'chunk does not unpack ({type(err).__name__}: {err})')
        for record in records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, McapChannel):
                self._add_channel(record, schemas, offset)
            elif isinstance(record, Message):
                self._count(record, offset)

    def _read_plain(self, opcode, record_stream, length, offset, schemas) -> None:
        if opcode == Opcode.SCHEMA:
            schema = Schema.read(record_stream)
            schemas[schema.id] = schema
        elif opcode == Opcode.CHANNEL:
            self._add_channel(McapChannel.read(record_stream), schemas, offset)
        else:
            self._count(Message.read(record_stream, length), offset)

    def _add_channel(self, channel: McapChannel, schemas, offset: int) -> None:
        if channel.schema_id != 0 and channel.schema_id not in schemas:
            self._fail(offset, f'channel {channel.topic} refers to schema {channel.schema_id}, never defined')
        schema = schemas.get(channel.schema_id)
        self._channel_topic[channel.id] = channel.topic
        self.channels[channel.topic] = RecordedChannel(
            channel.topic, schema.name if schema else '', schema.encoding if schema else '',
            schema.data.decode(errors='replace') if schema else '', channel.message_encoding,
            channel.metadata.get('offered_qos_profiles', ''))
        self.counts.setdefault(channel.topic, 0)

    def _count(self, message: Message, offset: int) -> None:
        topic = self._channel_topic.get(message.channel_id)
        if topic is None:
            self._fail(offset, f'a message on channel id {message.channel_id}, never declared')
        self.counts[topic] += 1
        first, last = self.times.get(topic, (message.log_time, message.log_time))
        self.times[topic] = (min(first, message.log_time), max(last, message.log_time))
        self.start_ns = message.log_time if self.start_ns is None else min(self.start_ns, message.log_time)
        self.end_ns = message.log_time if self.end_ns is None else max(self.end_ns, message.log_time)

    # --- reading ---------------------------------------------------------------------
    @property
    def message_count(self) -> int:
        return sum(self.counts.values())

    def check_topics(self, topics) -> list[str]:
        """The topics asked for, each known and usable here; EpisodeError names the first that is not."""
        topics = list(topics) if topics else sorted(self.channels)
        for topic in topics:
            if topic not in self.channels:
                raise EpisodeError(f'{self.path}: unknown topic {topic}: the recording has '
                                   f'{", ".join(sorted(self.channels)) or "no channels"}')
            problem = self.channels[topic].problem
            if problem:
                raise EpisodeError(f'{self.path}: {problem}')
        return topics

    def messages(self, topics=None):
        """RecordedMessage in file order (the order they were recorded), for `topics` or all."""
        wanted = set(self.check_topics(topics))
        with open(self.path, 'rb') as stream:
            for offset, opcode, length in self._data_records:
                stream.seek(offset + RECORD_PREFIX)
                record_stream = ReadDataStream(io.BytesIO(stream.read(length)))
                if opcode == Opcode.CHUNK:
                    records = breakup_chunk(Chunk.read(record_stream))
                else:
                    records = [Message.read(record_stream, length)]
                for record in records:
                    if isinstance(record, Message):
                        topic = self._channel_topic[record.channel_id]
                        if topic in wanted:
                            yield RecordedMessage(topic, record.log_time, record.publish_time,
                                                  record.sequence, record.data)

    def decoded(self, topics=None):
        """(RecordedMessage, decoded message) with mcap_ros2's decoder, from the file's own schemas."""
        from mcap_ros2._dynamic import generate_dynamic
        decoders = {}
        for message in self.messages(topics):
            channel = self.channels[message.topic]
            if message.topic not in decoders:
                decoders[message.topic] = generate_dynamic(channel.type_name, channel.schema_text)[channel.type_name]
            yield message, decoders[message.topic](message.data)
