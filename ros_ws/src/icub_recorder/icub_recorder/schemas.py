"""ROS 2 message schemas in the `ros2msg` form rosbag2 writes into MCAP. Pure: no rclpy.

A schema is the type's .msg text followed by every type it uses, each after a line of 80
'=' and `MSG: pkg/msg/Type`, so that a reader with none of our packages installed (Foxglove,
rosbags, `ros2 bag` elsewhere) can decode the CDR bytes. The .msg files are the installed
interface definitions (share/<pkg>/msg/), the same ones the message classes were built from.
"""
from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

SEPARATOR = '=' * 80
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


class SchemaError(LookupError):
    """A message type whose definition cannot be found or read; the text says which and why."""


def split_type(type_name: str) -> tuple[str, str]:
    """'sensor_msgs/msg/Image' or 'sensor_msgs/Image' -> ('sensor_msgs', 'Image')."""
    parts = type_name.strip().split('/')
    if len(parts) == 3 and parts[1] == 'msg' and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise SchemaError(f'{type_name!r} is not a message type name (package/msg/Type)')


def full_name(type_name: str) -> str:
    package, name = split_type(type_name)
    return f'{package}/msg/{name}'


def share_dirs() -> list[Path]:
    """Where installed interface definitions live: every AMENT_PREFIX_PATH entry, then this
    interpreter's prefix (the PyPI ROS packages install share/ into the virtualenv)."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes += [sys.prefix]
    return [Path(p) / 'share' for p in dict.fromkeys(prefixes)]


def msg_file(type_name: str) -> Path:
    package, name = split_type(type_name)
    for share in share_dirs():
        path = share / package / 'msg' / f'{name}.msg'
        if path.is_file():
            return path
    raise SchemaError(f'no definition of {full_name(type_name)}: {package}/msg/{name}.msg is in none of '
                      f'{", ".join(str(s) for s in share_dirs())}')


def field_types(msg_text: str, package: str) -> list[str]:
    """The non-primitive types a .msg text uses, as 'pkg/msg/Type', in order of appearance."""
    used = []
    for line in msg_text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        type_token = line.split()[0]  # constants ("uint8 DEBUG=10") have primitive types
        base = type_token.split('[', 1)[0].split('<=', 1)[0]
        if base in PRIMITIVES:
            continue
        used.append(full_name(base if '/' in base else f'{package}/{base}'))
    return list(dict.fromkeys(used))


def ros2msg_schema(type_name: str) -> str:
    """The concatenated definition of `type_name` and, depth first, of every type it uses."""
    root = full_name(type_name)
    texts: dict[str, str] = {}
    pending = [root]
    while pending:
        current = pending.pop(0)
        if current in texts:
            continue
        path = msg_file(current)
        try:
            text = path.read_text()
        except OSError as err:
            raise SchemaError(f'cannot read {path}: {err.strerror}') from None
        texts[current] = text
        package, _ = split_type(current)
        pending.extend(t for t in field_types(text, package) if t not in texts)
    parts = [texts[root].rstrip('\n')]
    for name, text in texts.items():
        if name != root:
            parts.append(f'{SEPARATOR}\nMSG: {name}\n{text.rstrip(chr(10))}')
    return '\n'.join(parts) + '\n'


def message_class(type_name: str):
    """The Python class of a message type ('std_msgs/msg/String' -> std_msgs.msg.String)."""
    package, name = split_type(type_name)
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        raise SchemaError(f'message type {full_name(type_name)} is not installed here '
                          f'(no Python module {package}.msg with {name})') from None


def type_name_of(msg_class) -> str:
    """'sensor_msgs/msg/Image' for sensor_msgs.msg.Image (the name rosbag2 records)."""
    module = msg_class.__module__.split('.')
    return f'{module[0]}/msg/{msg_class.__name__}'
