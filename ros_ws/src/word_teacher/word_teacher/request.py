"""A teach request: which new word, with which tool, shown how. Pure: no rclpy, no torch.

On `grounding/teach` a request is one JSON object (scripts/teach.sh writes it):

    {"word": "TAP", "tool": "HAMMER", "target": [-0.26, 0.14, 0.03], "iterative": false,
     "abstract": "MAKE"}
    {"undo": true}                      the model before the last lesson serves again

`target` is an IK hand target in the lexicon's frame (root_link, metres), as the lexicon gives
each action one; the arm goes home -> target -> home once, or three times with "iterative".
`"trajectory": true` in its place shows the arm the trajectory_msgs/JointTrajectory last
published on `grounding/teach/trajectory` (demonstration.Planner.from_trajectory).
`abstract` is optional: without it the word gets the abstract word the lexicon gives every
action alike (USE for each iterative one, MAKE for each single one, in the paper's lexicon).

`check_words` holds a request against the lexicon the robot runs: a word it has (an action,
an abstract word or a tool, in any case), a tool it does not have, or an abstract command
that already names another action ("MAKE HAMMER" naming two actions) is refused with one line.
"""
from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, replace

WORD = re.compile(r'[A-Z][A-Z_-]{0,23}')
MAX_REQUEST_CHARS = 2000


class TeachError(ValueError):
    """A request that is not taught (the text, one line, says why); nothing was changed."""


@dataclass(frozen=True)
class TeachRequest:
    word: str
    tool: str
    target: tuple[float, float, float] | None   # None: shown by the published trajectory
    iterative: bool = False
    abstract: str | None = None
    trajectory: bool = False

    @property
    def command(self) -> str:
        return f'{self.word} {self.tool}'


@dataclass(frozen=True)
class UndoRequest:
    pass


def parse_request(text: str) -> TeachRequest | UndoRequest:
    """The request a `grounding/teach` message holds; TeachError naming what is wrong."""
    if len(text) > MAX_REQUEST_CHARS:
        raise TeachError(f'a teach request is one JSON object of at most {MAX_REQUEST_CHARS} characters')
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as err:
        raise TeachError(f'a teach request is a JSON object, this is not JSON ({err.msg})') from None
    if not isinstance(raw, dict):
        raise TeachError('a teach request is a JSON object with "word", "tool" and "target"')
    if raw.get('undo') is True and set(raw) == {'undo'}:
        return UndoRequest()
    unknown = set(raw) - {'word', 'tool', 'target', 'trajectory', 'iterative', 'abstract'}
    if unknown:
        raise TeachError(f'unknown field(s) {", ".join(sorted(unknown))} (a request has word, tool, target or '
                         'trajectory, iterative, abstract; or only "undo": true)')
    word, tool = _word(raw.get('word'), 'word'), _word(raw.get('tool'), 'tool')
    abstract = None if raw.get('abstract') in (None, '') else _word(raw['abstract'], 'abstract')
    iterative = raw.get('iterative', False)
    if not isinstance(iterative, bool):
        raise TeachError('"iterative" must be true or false')
    if abstract == word:
        raise TeachError(f'{word} cannot be its own abstract word')
    trajectory = raw.get('trajectory', False)
    if trajectory not in (True, False):
        raise TeachError('"trajectory" must be true (the one published on grounding/teach/trajectory) or false')
    if trajectory == ('target' in raw):
        raise TeachError('a demonstration is a "target" (x, y, z) or "trajectory": true, one of them')
    if trajectory:
        return TeachRequest(word, tool, None, iterative, abstract, trajectory=True)
    target = raw.get('target')
    if (not isinstance(target, list) or len(target) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in target)):
        raise TeachError('"target" must be three finite numbers, the hand position x, y, z in metres')
    return TeachRequest(word, tool, tuple(float(v) for v in target), iterative, abstract)


def _word(value, field: str) -> str:
    if not isinstance(value, str) or not WORD.fullmatch(value.strip().upper()):
        raise TeachError(f'"{field}" must be one word of letters (up to 24), not {value!r}')
    return value.strip().upper()


def check_words(request: TeachRequest, lexicon: dict) -> TeachRequest:
    """The request with its abstract word settled, if the lexicon can take it; else TeachError."""
    actions = {a['name']: a for a in lexicon['actions']}
    tools = [t['name'] for t in lexicon['tools']]
    abstract_words = list(lexicon['abstract_words'])
    taken = {**{n: 'an action' for n in actions}, **{n: 'an abstract word' for n in abstract_words},
             **{n: 'a tool' for n in tools}}
    if request.word in taken:
        raise TeachError(f'{request.word} is already a word of the lexicon ({taken[request.word]})')
    if request.tool not in tools:
        raise TeachError(f'no tool {request.tool} in the lexicon: a word is taught with one of its tools '
                         f'({", ".join(tools)})')
    abstract = request.abstract or _abstract_for(request.iterative, actions.values())
    if abstract in taken and taken[abstract] != 'an abstract word':
        raise TeachError(f'{abstract} is already a word of the lexicon ({taken[abstract]}), not an abstract word')
    named = [a['name'] for a in actions.values() if a['abstract'] == abstract and a['tool'] == request.tool]
    if named:
        raise TeachError(f'"{abstract} {request.tool}" already names {named[0]}: give {request.word} another '
                         'abstract word (--abstract WORD)')
    return replace(request, abstract=abstract)


def _abstract_for(iterative: bool, actions) -> str:
    words = {a['abstract'] for a in actions if a['iterative'] == iterative}
    if len(words) != 1:
        kind = 'iterative' if iterative else 'single'
        raise TeachError(f'the lexicon gives its {kind} actions {len(words)} abstract words: '
                         'name one (--abstract WORD)')
    return words.pop()


def grown_lexicon(request: TeachRequest, lexicon: dict) -> dict:
    """The lexicon with the checked request's action (and its abstract word, if new) added."""
    action = {'name': request.word, 'target': list(request.target), 'iterative': request.iterative,
              'abstract': request.abstract, 'tool': request.tool}
    abstract_words = list(lexicon['abstract_words'])
    if request.abstract not in abstract_words:
        abstract_words.append(request.abstract)
    return dict(lexicon, actions=list(lexicon['actions']) + [action], abstract_words=abstract_words)
