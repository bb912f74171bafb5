"""Writes one recording as MCAP: ros2msg schemas, CDR messages, chunks. Pure: no rclpy.

The file is written through an unbuffered stream, so each chunk reaches the kernel the
moment the mcap writer finishes it: a recorder killed with SIGKILL leaves a file that holds
every chunk written so far (readable by a stream reader, or made whole with
`icub_recording recover`). `flush()` closes the chunk in progress; the node calls it
periodically, so a quiet topic is not held in memory for long either.
"""
from __future__ import annotations

import errno
import os
from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType, Writer

from .schemas import ros2msg_schema

PROFILE = 'ros2'          # what rosbag2 writes; rosbags refuses other profiles
LIBRARY = 'icub_recorder'
COMPRESSION = {'none': CompressionType.NONE, 'lz4': CompressionType.LZ4, 'zstd': CompressionType.ZSTD}


class RecordingError(OSError):
    """The output cannot be written; the text names the file and the problem."""


def describe_os_error(path: Path, err: OSError) -> str:
    if err.errno == errno.ENOSPC:
        problem = 'disk full (no space left on device)'
    elif err.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        problem = f'not writable ({err.strerror})'
    elif err.errno == errno.ENOENT:
        problem = f'its folder {path.parent} does not exist'
    elif err.errno == errno.ENOTDIR:
        problem = f'a part of the path is not a folder ({err.strerror})'
    elif err.errno == errno.EISDIR:
        problem = 'it is a folder'
    else:
        problem = err.strerror or str(err)
    return f'{path}: {problem}'


class _UnbufferedFile:
    """A write-through file: every write() goes to the kernel at once, so what the mcap
    writer has written survives the process being killed. tell() is tracked, not asked."""

    def __init__(self, path: Path):
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.position = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self.fd, view)
            view = view[written:]
        self.position += len(data)
        return len(data)

    def tell(self) -> int:
        return self.position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


@dataclass
class ChannelInfo:
    topic: str
    type_name: str
    channel_id: int
    count: int = 0


@dataclass
class EpisodeWriter:
    """Open with `EpisodeWriter.create(path)`; `add_channel`, `write`, `close(metadata)`."""
    path: Path
    writer: Writer
    stream: _UnbufferedFile
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    schema_ids: dict[str, int] = field(default_factory=dict)
    bytes_written: int = 0
    closed: bool = False

    @classmethod
    def create(cls, path, chunk_size: int = 1 << 20, compression: str = 'none') -> 'EpisodeWriter':
        path = Path(path)
        if compression not in COMPRESSION:
            raise ValueError(f'compression must be one of {", ".join(COMPRESSION)}, got {compression!r}')
        try:
            stream = _UnbufferedFile(path)
        except OSError as err:
            raise RecordingError(describe_os_error(path, err)) from None
        writer = Writer(stream, chunk_size=chunk_size, compression=COMPRESSION[compression])
        episode = cls(path, writer, stream)
        episode._guard(lambda: writer.start(profile=PROFILE, library=LIBRARY))
        return episode

    def _guard(self, action):
        try:
            return action()
        except OSError as err:
            self.stream.close()
            self.closed = True
            raise RecordingError(describe_os_error(self.path, err)
                                 + f'; the file holds what was written before ({self.message_count} '
                                 'messages written, up to the last complete chunk)') from None

    @property
    def message_count(self) -> int:
        return sum(c.count for c in self.channels.values())

    def add_channel(self, topic: str, type_name: str, offered_qos_profiles: str = '',
                    schema_text: str | None = None) -> ChannelInfo:
        """Register `topic` (schema once per type, the installed definition unless
        `schema_text` is given). SchemaError if the type has no definition."""
        if topic in self.channels:
            return self.channels[topic]
        if type_name not in self.schema_ids:
            schema = (schema_text if schema_text is not None else ros2msg_schema(type_name)).encode()
            self.schema_ids[type_name] = self._guard(
                lambda: self.writer.register_schema(type_name, 'ros2msg', schema))
        metadata = {'offered_qos_profiles': offered_qos_profiles} if offered_qos_profiles else {}
        channel_id = self._guard(lambda: self.writer.register_channel(
            topic, 'cdr', self.schema_ids[type_name], metadata))
        self.channels[topic] = ChannelInfo(topic, type_name, channel_id)
        return self.channels[topic]

    def write(self, topic: str, cdr: bytes, log_time_ns: int, publish_time_ns: int, sequence: int = 0) -> None:
        channel = self.channels[topic]
        self._guard(lambda: self.writer.add_message(channel.channel_id, log_time_ns, cdr, publish_time_ns,
                                                    sequence & 0xFFFFFFFF))
        channel.count += 1
        self.bytes_written += len(cdr)

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the kernel."""
        self._guard(self.writer.flush)

    def close(self, metadata: dict[str, dict[str, str]] | None = None) -> None:
        """Metadata records (name -> string map), then the summary and footer."""
        if self.closed:
            return
        for name, values in (metadata or {}).items():
            values = {str(k): str(v) for k, v in values.items()}
            self._guard(lambda: self.writer.add_metadata(name, values))
        self._guard(self.writer.finish)
        self.stream.close()
        self.closed = True
