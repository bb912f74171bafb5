"""The lexicon: actions, tools and their properties, read from one JSON data file.

Adding a word or a tool means editing `data/lexicon.json` (or another lexicon file), not
Python (docs/lexicon.md). Every check here names the entry it rejects, so a typo in the file
is found at load time. Beyond the fields' syntax a lexicon must keep these rules (`RULES`);
the first one broken is the error, naming the rule, and nothing is written. A target the
right hand cannot reach is the fifth rule; it needs the inverse kinematics, so the dataset
maker checks it (icub_sim.dataset, before recording or writing anything).
"""
from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

SIZES = ('small', 'big')
LEXICON_ENV = 'ICUB_LEXICON'


RULES = {
    'tool_without_action': 'a tool without an action: every tool must afford at least one action',
    'abstract_without_grounding': 'an abstract word without a grounding: every abstract word must be '
                                  'the abstract word of at least one action',
    'duplicate_word': 'duplicate words: every action, abstract and object word is one word only once',
    'same_looking_tools': 'tools that look the same: two tools with one size, colour and shape cannot be '
                          'told apart by the feature input',
    'unreachable_target': 'an unreachable target: the right hand must reach every action\'s target',
    'too_many_shapes': 'more shapes than the feature encoding holds',
}


class LexiconError(ValueError):
    """The lexicon file is missing, unreadable or has an invalid entry. `rule`: the key of
    the RULES entry broken, or None for a syntax error."""

    def __init__(self, message, rule=None):
        super().__init__(message)
        self.rule = rule


def rule_error(source: str, rule: str, detail: str) -> LexiconError:
    return LexiconError(f'{source}: breaks the rule "{RULES[rule]}": {detail}', rule)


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
        """The first basic action that the tool affords (CHOP for KNIFE)."""
        return self.actions_for_tool(tool_name)[0]

    def actions_for_tool(self, tool_name: str) -> tuple[Action, ...]:
        """Every basic action the tool affords, in file order (a many-to-many lexicon has several)."""
        found = tuple(a for a in self.actions if a.tool == tool_name.upper())
        if not found:
            raise KeyError(f'no action uses tool {tool_name!r}')
        return found

    def grounding(self, abstract_word: str) -> tuple[Action, ...]:
        """The basic actions an abstract word stands for (USE: the iterative ones)."""
        return tuple(a for a in self.actions if a.abstract == abstract_word.upper())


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
    _check_unique([a.name for a in actions] + list(abstract_words) + [t.name for t in tools], 'word', source,
                  rule='duplicate_word')
    tool_names = {t.name for t in tools}
    for action in actions:
        if action.tool not in tool_names:
            raise LexiconError(f'{source}: action {action.name} uses unknown tool {action.tool!r}')
    check_rules(tools, actions, abstract_words, shapes, source)
    return Lexicon(home, orientation, abstract_words, shapes, actions, tools, raw)


def check_rules(tools, actions, abstract_words, shapes, source: str) -> None:
    """The rules a syntactically valid lexicon must keep (RULES), in a fixed order."""
    from .features import SHAPE_SLICE  # features imports this module: import it late
    capacity = SHAPE_SLICE.stop - SHAPE_SLICE.start
    if len(shapes) > capacity:
        raise rule_error(source, 'too_many_shapes', f'{len(shapes)} shapes, the feature encoding has {capacity}')
    used_tools = {a.tool for a in actions}
    for tool in tools:
        if tool.name not in used_tools:
            raise rule_error(source, 'tool_without_action', f'tool {tool.name} is the tool of no action')
    grounded = {a.abstract for a in actions}
    for word in abstract_words:
        if word not in grounded:
            raise rule_error(source, 'abstract_without_grounding', f'abstract word {word} is the abstract word '
                             'of no action')
    looks = {}
    for tool in tools:
        look = (tool.size, tool.colour, tool.shape)
        if look in looks:
            raise rule_error(source, 'same_looking_tools', f'tools {looks[look]} and {tool.name} are both '
                             f'{" ".join(look)}')
        looks[look] = tool.name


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


def _check_unique(names, kind: str, source: str, rule: str | None = None) -> None:
    seen = set()
    for name in names:
        if name in seen:
            if rule:
                raise rule_error(source, rule, f'{kind} {name!r} appears twice')
            raise LexiconError(f'{source}: duplicate {kind} {name!r}')
        seen.add(name)
