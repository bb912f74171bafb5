import pytest

from grounding_net.verbal_command import VerbalCommandError, parse_command
from icub_sim.lexicon import load_lexicon

LEXICON = load_lexicon()
ACTIONS, OBJECTS = LEXICON.action_words, LEXICON.object_words


def parse(text):
    return parse_command(text, ACTIONS, OBJECTS)


@pytest.mark.parametrize('text, expected', [
    ('USE KNIFE', ('USE', 'KNIFE')),
    ('cut [with] saw', ('CUT', 'SAW')),
    ('MAKE [a] SLICER', ('MAKE', 'SLICER')),
    ('  chop   with the  Knife ', ('CHOP', 'KNIFE')),
    ('use an hammer.', ('USE', 'HAMMER')),
])
def test_accepts_two_content_words_ignoring_case_brackets_and_fillers(text, expected):
    command = parse(text)
    assert (command.action_word, command.object_word) == expected


@pytest.mark.parametrize('text, fragment', [
    ('', 'empty command'),
    ('   ', 'empty command'),
    ('USE', 'got 1'),
    ('USE KNIFE HAMMER', 'got 3'),
    ('USE SPOON', 'unknown word SPOON'),
    ('KNIFE USE', 'word order'),
    ('KNIFE HAMMER', 'KNIFE is not an action word'),
    ('USE CHOP', 'CHOP is not an object word'),
])
def test_rejects_with_a_reason(text, fragment):
    with pytest.raises(VerbalCommandError, match=fragment):
        parse(text)


def test_unknown_word_message_lists_the_known_words():
    with pytest.raises(VerbalCommandError) as err:
        parse('FLY KITE')
    message = str(err.value)
    assert 'FLY' in message and 'KITE' in message
    assert all(word in message for word in ACTIONS + OBJECTS)
