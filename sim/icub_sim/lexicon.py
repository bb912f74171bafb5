"""The lexicon: actions, tools and their properties, read from one JSON data file.

Adding a word or a tool means editing `data/lexicon.json`, not Python. Every check here
names the entry it rejects, so a typo in the file is found at load time.
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

SIZES = ('small', 'big')
LEXICON_ENV = 'ICUB_LEXICON'


class LexiconError(ValueError):
    """The lexicon file is missing, unreadable or has an invalid entry."""


@dataclass(frozen=True)
class Part:
    """One primitive of a tool: a box (lx, ly, lz) or a cylinder (radius, height) at (x, y)."""
    kind: str
    dims: tuple[float, ...]
    at: tuple[float, float]

    @property
    def height(self) -> float:
        return self.dims[2] if self.kind == 'box' else self.dims[1]


@dataclass(frozen=True)
class Tool:
    name: str
    size: str
    colour: str
    colour_code: tuple[int, int, int]
    rgb: tuple[float, float, float]
    shape: str
    shape_index: int
    parts: tuple[Part, ...]

    @property
    def is_big(self) -> bool:
        return self.size == 'big'


@dataclass(frozen=True)
class Action:
    name: str
    target: tuple[float, float, float]
    iterative: bool
    abstract: str
    tool: str


@dataclass(frozen=True)
class Lexicon:
    home: tuple[float, float, float]
    orientation_axis_angle: tuple[float, float, float, float]
    abstract_words: tuple[str, ...]
    shapes: tuple[str, ...]
    actions: tuple[Action, ...]
    tools: tuple[Tool, ...]
    raw: dict

    @property
    def action_words(self) -> tuple[str, ...]:
        """Action-word one-hot order: basic actions in file order, then the abstract words."""
        return tuple(a.name for a in self.actions) + self.abstract_words

    @property
    def object_words(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.tools)

    def tool(self, name: str) -> Tool:
        for tool in self.tools:
            if tool.name == name.upper():
                return tool
        raise KeyError(f'unknown tool {name!r}; known tools: {", ".join(self.object_words)}')

    def action(self, name: str) -> Action:
        for action in self.actions:
            if action.name == name.upper():
                return action
        raise KeyError(f'unknown action {name!r}; known actions: {", ".join(a.name for a in self.actions)}')

    def action_for_tool(self, tool_name: str) -> Action:
        """The basic action that the tool affords (CHOP for KNIFE)."""
        for action in self.actions:
            if action.tool == tool_name.upper():
                return action
        raise KeyError(f'no action uses tool {tool_name!r}')


def lexicon_digest(raw: dict) -> str:
    """sha256 of the lexicon's canonical JSON: which lexicon a data set or a network was made for."""
    canonical = json.dumps(raw, sort_keys=True, separators=(',', ':'))
    return hashlib.sha256(canonical.encode()).hexdigest()


def repo_root() -> Path:
    return Path(__file__).resolve().parents[2]


def default_lexicon_path() -> Path:
    return Path(os.environ.get(LEXICON_ENV, repo_root() / 'data' / 'lexicon.json'))


def load_lexicon(path: str | os.PathLike | None = None) -> Lexicon:
    path = Path(path) if path is not None else default_lexicon_path()
    try:
        raw = json.loads(path.read_text())
    except FileNotFoundError:
        raise LexiconError(f'lexicon file not found: {path}') from None
    except json.JSONDecodeError as err:
        raise LexiconError(f'lexicon file {path} is not valid JSON: {err}') from None
    return parse_lexicon(raw, source=str(path))


def parse_lexicon(raw: dict, source: str = '<lexicon>') -> Lexicon:
    try:
        shapes = tuple(raw['shapes'])
        colours = raw['colours']
        abstract_words = tuple(w.upper() for w in raw['abstract_words'])
        tools = tuple(_parse_tool(entry, shapes, colours, source) for entry in raw['tools'])
        actions = tuple(_parse_action(entry, abstract_words, source) for entry in raw['actions'])
        home = _vector(raw['home'], 3, f'{source}: home')
        orientation = _vector(raw['orientation_axis_angle'], 4, f'{source}: orientation_axis_angle')
    except KeyError as err:
        raise LexiconError(f'{source}: missing field {err}') from None
    _check_unique(shapes, 'shape', source)
    _check_unique([t.name for t in tools], 'tool', source)
    _check_unique([a.name for a in actions] + list(abstract_words), 'action word', source)
    tool_names = {t.name for t in tools}
    for action in actions:
        if action.tool not in tool_names:
            raise LexiconError(f'{source}: action {action.name} uses unknown tool {action.tool!r}')
    return Lexicon(home, orientation, abstract_words, shapes, actions, tools, raw)


def _parse_tool(entry: dict, shapes: tuple[str, ...], colours: dict, source: str) -> Tool:
    name = str(entry.get('name', '')).upper()
    where = f'{source}: tool {name or entry!r}'
    if not name:
        raise LexiconError(f'{where}: has no name')
    if entry.get('shape') not in shapes:
        raise LexiconError(f'{where}: unknown shape {entry.get("shape")!r}; known shapes: {", ".join(shapes)}')
    if entry.get('size') not in SIZES:
        raise LexiconError(f'{where}: size must be one of {SIZES}, not {entry.get("size")!r}')
    colour = entry.get('colour')
    if colour not in colours:
        raise LexiconError(f'{where}: unknown colour {colour!r}; known colours: {", ".join(colours)}')
    code = tuple(int(bit) for bit in colours[colour]['code'])
    if len(code) != 3 or any(bit not in (0, 1) for bit in code):
        raise LexiconError(f'{source}: colour {colour}: code must be three bits')
    parts = tuple(_parse_part(p, where) for p in entry.get('parts', ()))
    if not parts:
        raise LexiconError(f'{where}: needs at least one part')
    return Tool(name, entry['size'], colour, code, tuple(colours[colour]['rgb']), entry['shape'],
                shapes.index(entry['shape']), parts)


def _parse_part(part: dict, where: str) -> Part:
    at = _vector(part.get('at', (0.0, 0.0)), 2, f'{where}: part position')
    if 'box' in part:
        return Part('box', _positive(part['box'], 3, f'{where}: box'), at)
    if 'cylinder' in part:
        return Part('cylinder', _positive(part['cylinder'], 2, f'{where}: cylinder'), at)
    raise LexiconError(f'{where}: a part must be a "box" or a "cylinder": {part!r}')


def _parse_action(entry: dict, abstract_words: tuple[str, ...], source: str) -> Action:
    name = str(entry.get('name', '')).upper()
    where = f'{source}: action {name or entry!r}'
    if not name:
        raise LexiconError(f'{where}: has no name')
    abstract = str(entry.get('abstract', '')).upper()
    if abstract not in abstract_words:
        raise LexiconError(f'{where}: abstract word {abstract!r} is not one of {abstract_words}')
    if not isinstance(entry.get('iterative'), bool):
        raise LexiconError(f'{where}: "iterative" must be true or false')
    return Action(name, _vector(entry.get('target'), 3, f'{where}: target'), entry['iterative'],
                  abstract, str(entry.get('tool', '')).upper())


def _vector(values, length: int, where: str) -> tuple[float, ...]:
    try:
        vector = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise LexiconError(f'{where}: expected {length} numbers, got {values!r}') from None
    if len(vector) != length:
        raise LexiconError(f'{where}: expected {length} numbers, got {len(vector)}')
    return vector


def _positive(values, length: int, where: str) -> tuple[float, ...]:
    vector = _vector(values, length, where)
    if any(v <= 0 for v in vector):
        raise LexiconError(f'{where}: dimensions must be positive, got {vector}')
    return vector


def _check_unique(names, kind: str, source: str) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise LexiconError(f'{source}: duplicate {kind} {name!r}')
        seen.add(name)
