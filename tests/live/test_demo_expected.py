"""What the demo (scripts/demo.sh) expects a command to do comes from the lexicon in use: on
the many-to-many lexicon "MAKE KNIFE" is SLICE and "USE KNIFE" CHOP, not the KNIFE's first
action; on the paper's lexicon every command with a tool in view expects that tool's one
action. Pure: the lexicon files, no graph."""
import json

import pytest
from rosgraph import ROOT

from icub_tools.demo import TOUR_COMMANDS, default_tour, expected_action, parse_pairs

PAPER = json.loads((ROOT / 'data' / 'lexicon.json').read_text())
MANY = json.loads((ROOT / 'data' / 'lexicon_many_to_many.json').read_text())


@pytest.mark.parametrize('word, tool, action', [
    ('USE', 'KNIFE', 'CHOP'), ('MAKE', 'KNIFE', 'SLICE'), ('MAKE', 'BRUSH', 'SCRAWL'), ('USE', 'BRUSH', 'PAINT'),
    ('SLICE', 'KNIFE', 'SLICE'), ('CHOP', 'KNIFE', 'CHOP'),
    # a word the KNIFE does not afford: the seen tool's action of the word's class
    ('DRAW', 'KNIFE', 'CHOP'), ('SCRIBBLE', 'KNIFE', 'SLICE')])
def test_many_to_many_expects_the_action_the_word_grounds_for_that_tool(word, tool, action):
    assert expected_action(MANY, word, tool) == action


def test_the_paper_lexicon_expects_the_seen_tools_one_action_whatever_the_word():
    for a in PAPER['actions']:
        for word in [b['name'] for b in PAPER['actions']] + PAPER['abstract_words']:
            assert expected_action(PAPER, word, a['tool']) == a['name'], (word, a['tool'])


def test_an_unknown_tool_is_refused():
    with pytest.raises(ValueError, match='SPOON'):
        expected_action(MANY, 'USE', 'SPOON')


def test_the_default_tour_is_the_lexicons_own():
    many = default_tour(MANY)
    assert len(many) == TOUR_COMMANDS
    assert many[:4] == ['CHOP KNIFE=KNIFE', 'USE KNIFE=KNIFE', 'SLICE KNIFE=KNIFE', 'MAKE KNIFE=KNIFE']
    paper = default_tour(PAPER)
    assert paper[:4] == ['CHOP KNIFE=KNIFE', 'USE KNIFE=KNIFE', 'SLICE SLICER=SLICER', 'MAKE SLICER=SLICER']
    for lexicon, name in ((MANY, 'dataset_many_to_many.json'), (PAPER, 'dataset_v1.json')):
        dataset = json.loads((ROOT / 'data' / name).read_text())
        assert len(parse_pairs(default_tour(lexicon), dataset)) == TOUR_COMMANDS   # every word and tool known
