"""The held-out splits, the stage IV word choice and the growth lexicons, all derived from the
lexicon (grounding_lab.generalisation, stage4, growth); the trainings are scripts/generalise.sh."""
import json

import pytest

from grounding_lab import generalisation, growth, stage4
from grounding_lab.data import load_dataset
from icub_sim.lexicon import parse_lexicon, repo_root

ROOT = repo_root()
PAPER = load_dataset(ROOT / 'data' / 'dataset_v1.json')
MANY = load_dataset(ROOT / 'data' / 'dataset_many_to_many.json')


@pytest.mark.parametrize('dataset, tools_per_fold', [(PAPER, 2), (MANY, 2)], ids=['paper', 'many_to_many'])
def test_splits_hold_out_abstract_commands_only(dataset, tools_per_fold):
    abstract = {generalisation.key(s) for s in dataset['sequences'] if s['stage'] == 3}
    _, loo = generalisation.split_folds(dataset, 'loo')
    assert sorted(k for fold in loo for k in fold) == sorted(abstract) and all(len(f) == 1 for f in loo)
    _, pairs = generalisation.split_folds(dataset, 'tool_pairs')
    assert sorted(k for fold in pairs for k in fold) == sorted(abstract)        # every one held out once
    for fold in pairs:
        assert len({o for _, _, o in fold}) == tools_per_fold
        # a fold holds out every abstract command of its tools
        assert {k for k in abstract if k[2] in {o for _, _, o in fold}} == set(fold)


@pytest.mark.parametrize('dataset', [PAPER, MANY], ids=['paper', 'many_to_many'])
def test_no_basic_pair_can_be_held_out_when_its_word_is_heard_once(dataset):
    reason, folds = generalisation.split_folds(dataset, 'basic_pairs')
    assert folds == [] and 'never heard' in reason


def test_a_lexicon_that_repeats_a_basic_word_allows_held_out_basic_pairs():
    """Two commands naming the same action word (here made by hand) make a basic pair holdable."""
    d = json.loads(json.dumps(MANY))
    extra = dict(next(s for s in d['sequences'] if s['stage'] == 2 and s['action'] == 'CHOP'), object_word='SAW',
                 tool='SAW')
    d['sequences'].append(extra)
    reason, folds = generalisation.split_folds(d, 'basic_pairs')
    assert reason is None
    assert (2, 'CHOP', 'KNIFE') in [f[0] for f in folds] and (2, 'CHOP', 'SAW') in [f[0] for f in folds]


def test_stage_four_adds_the_last_action_of_each_class():
    assert stage4.new_actions(PAPER) == ['PAINT', 'SCRAWL']
    old = stage4.split_dataset(PAPER, ['PAINT', 'SCRAWL'])
    paper_actions = {a['name'] for a in PAPER['lexicon']['actions']}
    assert {s['action'] for s in old['sequences']} == paper_actions - {'PAINT', 'SCRAWL'}
    assert old['action_words'] == PAPER['action_words']          # the layout keeps the new words' units


@pytest.mark.parametrize('tools', [12, 24, 48])
def test_growth_lexicons_keep_the_rules(tools):
    raw = growth.synthetic_lexicon(json.loads((ROOT / 'data' / 'lexicon.json').read_text()), tools)
    lex = parse_lexicon(raw, source=f'{tools} tools')
    assert len(lex.tools) == len(lex.actions) == tools
    assert len({a.target for a in lex.actions}) == tools
