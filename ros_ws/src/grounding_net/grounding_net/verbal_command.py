"""Parsing verbal commands ("USE KNIFE", "cut [with] saw", "MAKE a SLICE") against the lexicon.

Pure: no rclpy. A command is an action word followed by an object word; case does not
matter, bracketed words and the fillers with/a/an/the are ignored. Anything else is
rejected with a reason that says what was wrong and what would have been understood.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

FILLER_WORDS = frozenset({'WITH', 'A', 'AN', 'THE'})
WORD_ECHO_LIMIT = 24   # characters of one unknown word repeated in a reason
WORDS_ECHO_LIMIT = 5   # distinct unknown words repeated in a reason; the rest are counted
_BRACKETED = re.compile(r'\[[^\]]*\]')


class VerbalCommandError(ValueError):
    """The command cannot be carried out as given; the message says why."""


@dataclass(frozen=True)
class VerbalCommand:
    action_word: str
    object_word: str

    @property
    def text(self) -> str:
        return f'{self.action_word} {self.object_word}'


def content_words(text: str) -> list[str]:
    without_brackets = _BRACKETED.sub(' ', text)
    return [w for w in re.split(r'[\s,.;:!?]+', without_brackets.upper()) if w and w not in FILLER_WORDS]


def parse_command(text: str, action_words, object_words) -> VerbalCommand:
    """The (action word, object word) of `text`, or VerbalCommandError naming the problem."""
    if text is None or not text.strip():
        raise VerbalCommandError('empty command: say an action word and an object word, e.g. "USE KNIFE"')
    words = content_words(text)
    actions, objects = tuple(action_words), tuple(object_words)
    unknown = [w for w in words if w not in actions and w not in objects]
    if unknown:
        raise VerbalCommandError(
            f'unknown word{"s" if len(unknown) > 1 else ""} {_some_words(unknown)}; '
            f'known action words: {", ".join(actions)}; known object words: {", ".join(objects)}')
    if len(words) != 2:
        raise VerbalCommandError(
            f'expected two content words (an action word then an object word), got {len(words)}: '
            f'{_some_words(words, " ") or "(none)"}')
    action, obj = words
    if action in objects and obj in actions:
        raise VerbalCommandError(f'word order: the action word comes first ("{obj} {action}")')
    if action not in actions:
        raise VerbalCommandError(f'{action} is not an action word; known action words: {", ".join(actions)}')
    if obj not in objects:
        raise VerbalCommandError(f'{obj} is not an object word; known object words: {", ".join(objects)}')
    return VerbalCommand(action, obj)


def _some_words(words, separator: str = ', ') -> str:
    """The distinct words, each cut to WORD_ECHO_LIMIT, at most WORDS_ECHO_LIMIT of them: a
    reason names the problem without echoing a flood back."""
    distinct = list(dict.fromkeys(words))
    shown = [w if len(w) <= WORD_ECHO_LIMIT else w[:WORD_ECHO_LIMIT] + '...' for w in distinct[:WORDS_ECHO_LIMIT]]
    more = len(distinct) - len(shown)
    return separator.join(shown) + (f' and {more} more' if more > 0 else '')
