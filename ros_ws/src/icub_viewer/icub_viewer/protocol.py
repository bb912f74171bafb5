"""What a browser tab may send over the WebSocket, checked before anything is published.

Four requests exist: {"type": "command", "text": "USE KNIFE"} (-> /grounding/command),
{"type": "tool", "tool": "KNIFE"} (-> /sim/object), and for word_teacher (-> /grounding/teach)
{"type": "teach", "word": "TAP", "tool": "HAMMER", "target": [-0.26, 0.14, 0.03],
"iterative": false, "abstract": "MAKE"} ("iterative" and "abstract" optional) and
{"type": "undo"}. Anything else is refused with one reason; a refused message publishes
nothing. Whether a command or a new word makes sense (an unknown command, a word the lexicon
has) is grounding_net's or word_teacher's to judge: each answers on its status topic, which
the page shows, so the viewer passes any well-formed text through.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass

MAX_MESSAGE_CHARS = 2048
MAX_TEXT_CHARS = 200
NONE_TOOL = 'NONE'
FIELDS = {'command': 'text', 'tool': 'tool'}
TEACH_FIELDS = {'word', 'tool', 'target', 'iterative', 'abstract'}
TEACH_KINDS = ('teach', 'undo')  # both published on grounding/teach
UNDO_REQUEST = json.dumps({'undo': True})


class ClientMessageError(ValueError):
    """A tab's message that is refused; the text is the reason sent back to it."""


@dataclass(frozen=True)
class Request:
    kind: str  # 'command', 'tool', or 'teach' / 'undo' (text: word_teacher's JSON request)
    text: str


def parse_client_message(raw, tools) -> Request:
    """The request in `raw` (a WebSocket message), or ClientMessageError saying why not."""
    if not isinstance(raw, str):
        raise ClientMessageError('binary messages are not accepted; send a JSON text message')
    if len(raw) > MAX_MESSAGE_CHARS:
        raise ClientMessageError(f'message of {len(raw)} characters is too long (at most {MAX_MESSAGE_CHARS})')
    message = _json_object(raw)
    kind = message.get('type')
    if kind == 'teach':
        return Request('teach', teach_request(message, tools))
    if kind == 'undo':
        _no_extra_fields(message, set(), kind)
        return Request('undo', UNDO_REQUEST)
    if not isinstance(kind, str) or kind not in FIELDS:  # a list or an object is no type (nor hashable)
        raise ClientMessageError(f'unknown message type {kind!r}; expected "command", "tool", "teach" or "undo"')
    field = FIELDS[kind]
    _no_extra_fields(message, {field}, kind)
    value = _text(message, field)
    if kind == 'tool':
        return Request('tool', _known_tool(value, tools))
    return Request('command', value)


def teach_request(message: dict, tools) -> str:
    """word_teacher's JSON request for a tab's teach message (word and abstract trimmed and in
    capitals, as word_teacher reads them; the tool one of the lexicon's)."""
    _no_extra_fields(message, TEACH_FIELDS, 'teach')
    word = _text(message, 'word').strip().upper()
    if not word:
        raise ClientMessageError('"word" is empty: name the new word')
    tool = _known_tool(_text(message, 'tool'), tools, allow_none=False)
    iterative = message.get('iterative', False)
    if not isinstance(iterative, bool):
        raise ClientMessageError(f'"iterative" must be true or false, got {type(iterative).__name__}')
    request = {'word': word, 'tool': tool, 'target': _target(message.get('target')), 'iterative': iterative}
    abstract = message.get('abstract')
    if abstract is not None:
        abstract = _text(message, 'abstract').strip().upper()
    if abstract:  # '' or absent: word_teacher gives the lexicon's abstract word for the kind
        request['abstract'] = abstract
    return json.dumps(request)


def _json_object(raw: str) -> dict:
    try:
        message = json.loads(raw)
    except json.JSONDecodeError as err:
        raise ClientMessageError(f'not JSON: {err.msg} at character {err.pos}') from None
    except RecursionError:  # '[[[[...' nested deeper than the decoder goes
        raise ClientMessageError('not JSON this viewer reads: nested too deep') from None
    if not isinstance(message, dict):
        raise ClientMessageError(f'expected a JSON object, got {type(message).__name__}')
    return message


def _no_extra_fields(message: dict, allowed: set, kind: str) -> None:
    extra = sorted(set(message) - {'type', *allowed})
    if extra:
        raise ClientMessageError(f'unexpected fields {", ".join(map(str, extra))} in this {kind} message')


def _text(message: dict, field: str) -> str:
    value = message.get(field)
    if not isinstance(value, str):
        raise ClientMessageError(f'"{field}" must be a string, got {type(value).__name__}')
    if len(value) > MAX_TEXT_CHARS:
        raise ClientMessageError(f'"{field}" of {len(value)} characters is too long (at most {MAX_TEXT_CHARS})')
    if any(not ch.isprintable() for ch in value):
        raise ClientMessageError(f'"{field}" contains control characters')
    return value


def _target(value) -> list[float]:
    """Three finite numbers (x, y, z in metres). JSON's NaN, Infinity and a 400-digit integer
    all parse; none is a position."""
    if not isinstance(value, list) or len(value) != 3 or not all(finite_number(v) for v in value):
        raise ClientMessageError('"target" must be three finite numbers, the hand position x, y, z in metres')
    return [float(v) for v in value]


def finite_number(value) -> bool:
    """A JSON number that is a real finite one (not a bool, NaN, Infinity or a huge integer)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer too large for a float
        return False


def _known_tool(value: str, tools, allow_none: bool = True) -> str:
    name = value.strip().upper()
    known = (*tools, NONE_TOOL) if allow_none else tuple(tools)
    if name not in known:
        raise ClientMessageError(f'unknown tool {value!r}; known tools: {", ".join(known)}')
    return name
