"""What a browser tab may send over the WebSocket, checked before anything is published.

Two requests exist: {"type": "command", "text": "USE KNIFE"} (-> /grounding/command) and
{"type": "tool", "tool": "KNIFE"} (-> /sim/object). Anything else is refused with one
reason; a refused message publishes nothing. Whether a command makes sense (an empty or
unknown one) is grounding_net's to judge: it answers on /grounding/status, which the page
shows, so the viewer passes any well-formed text through.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

MAX_MESSAGE_CHARS = 2048
MAX_TEXT_CHARS = 200
NONE_TOOL = 'NONE'
FIELDS = {'command': 'text', 'tool': 'tool'}


class ClientMessageError(ValueError):
    """A tab's message that is refused; the text is the reason sent back to it."""


@dataclass(frozen=True)
class Request:
    kind: str  # 'command' or 'tool'
    text: str


def parse_client_message(raw, tools) -> Request:
    """The request in `raw` (a WebSocket message), or ClientMessageError saying why not."""
    if not isinstance(raw, str):
        raise ClientMessageError('binary messages are not accepted; send a JSON text message')
    if len(raw) > MAX_MESSAGE_CHARS:
        raise ClientMessageError(f'message of {len(raw)} characters is too long (at most {MAX_MESSAGE_CHARS})')
    try:
        message = json.loads(raw)
    except json.JSONDecodeError as err:
        raise ClientMessageError(f'not JSON: {err.msg} at character {err.pos}') from None
    if not isinstance(message, dict):
        raise ClientMessageError(f'expected a JSON object, got {type(message).__name__}')
    kind = message.get('type')
    if kind not in FIELDS:
        raise ClientMessageError(f'unknown message type {kind!r}; expected "command" or "tool"')
    field = FIELDS[kind]
    extra = sorted(set(message) - {'type', field})
    if extra:
        raise ClientMessageError(f'unexpected fields {", ".join(extra)} in a {kind} message')
    value = message.get(field)
    if not isinstance(value, str):
        raise ClientMessageError(f'"{field}" must be a string, got {type(value).__name__}')
    if len(value) > MAX_TEXT_CHARS:
        raise ClientMessageError(f'"{field}" of {len(value)} characters is too long (at most {MAX_TEXT_CHARS})')
    if any(not ch.isprintable() for ch in value):
        raise ClientMessageError(f'"{field}" contains control characters')
    if kind == 'tool':
        return Request('tool', _known_tool(value, tools))
    return Request('command', value)


def _known_tool(value: str, tools) -> str:
    name = value.strip().upper()
    known = (*tools, NONE_TOOL)
    if name not in known:
        raise ClientMessageError(f'unknown tool {value!r}; known tools: {", ".join(known)}')
    return name
