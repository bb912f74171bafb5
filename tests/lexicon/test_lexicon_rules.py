"""The lexicon's rules (icub_sim.lexicon.RULES): each broken rule is one clear error that names
it, and the dataset maker writes nothing."""
import copy
import json

import pytest

from icub_sim import dataset as dataset_maker
from icub_sim.lexicon import RULES, LexiconError, load_lexicon, parse_lexicon, repo_root

BASE = json.loads((repo_root() / 'data' / 'lexicon.json').read_text())
MANY = repo_root() / 'data' / 'lexicon_many_to_many.json'


def broken(rule):
    raw = copy.deepcopy(BASE)
    if rule == 'tool_without_action':
        raw['tools'].append(dict(raw['tools'][0], name='SPOON', size='big', colour='red', shape='h'))
    elif rule == 'abstract_without_grounding':
        raw['abstract_words'].append('DO')
    elif rule == 'duplicate_word':
        raw['actions'][1]['name'] = 'KNIFE'         # an action word that is also a tool's name
    elif rule == 'same_looking_tools':
        raw['tools'][1].update(size='small', colour='red', shape='bar')   # the SAW now looks like the KNIFE
    elif rule == 'too_many_shapes':
        raw['shapes'] = raw['shapes'] + ['star']
    return raw


@pytest.mark.parametrize('rule', ['tool_without_action', 'abstract_without_grounding', 'duplicate_word',
                                  'same_looking_tools', 'too_many_shapes'])
def test_a_broken_rule_is_one_error_naming_it(rule):
    with pytest.raises(LexiconError) as err:
        parse_lexicon(broken(rule), source='my.json')
    assert err.value.rule == rule
    assert RULES[rule] in str(err.value) and str(err.value).startswith('my.json: breaks the rule')


def test_the_shipped_lexicons_keep_every_rule():
    paper, many = load_lexicon(repo_root() / 'data' / 'lexicon.json'), load_lexicon(MANY)
    assert len(paper.tools) == len(paper.actions)
    # many-to-many: every tool affords one iterative and one non-iterative action
    for tool in many.object_words:
        assert sorted(a.iterative for a in many.actions_for_tool(tool)) == [False, True]
    assert {a.name: a.target for a in many.actions} == {a.name: a.target for a in paper.actions}


def test_dataset_maker_writes_nothing_for_a_broken_lexicon(tmp_path, capsys):
    bad = tmp_path / 'bad.json'
    bad.write_text(json.dumps(broken('tool_without_action')))
    out = tmp_path / 'dataset.json'
    assert dataset_maker.main(['--lexicon', str(bad), '--output', str(out), '--figure', '']) == 2
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]
    assert RULES['tool_without_action'] in capsys.readouterr().err


def test_dataset_maker_names_an_unreachable_target_and_writes_nothing(tmp_path, capsys):
    raw = copy.deepcopy(BASE)
    raw['actions'][3]['target'] = [0.4, 0.6, 0.5]      # POUND, far out of the right arm's reach
    lexicon = tmp_path / 'far.json'
    lexicon.write_text(json.dumps(raw))
    out = tmp_path / 'dataset.json'
    assert dataset_maker.main(['--lexicon', str(lexicon), '--output', str(out), '--figure', '']) == 2
    err = capsys.readouterr().err
    assert 'POUND' in err and 'reach' in err
    assert not out.exists()
