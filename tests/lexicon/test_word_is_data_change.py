"""A word is a data change, end to end, following docs/lexicon.md's
"How to add a word" step by step: a tool (MALLET), its basic action (TAP, a Table-1-style
target) and a new abstract word (STRIKE, grounded on the existing HIT and POUND and on TAP),
then make_dataset, train (short), evaluate and the live graph, with no code edit."""
import copy
import json
import subprocess

import pytest
import yaml
from livegraph import LiveGraph

from grounding_lab.data import Layout, load_dataset
from icub_sim.lexicon import load_lexicon, repo_root

ROOT = repo_root()
EXTENSION = json.loads((ROOT / 'tests' / 'lexicon' / 'extension.json').read_text())
VENV = ROOT / '.venv' / 'bin'


def extended_lexicon():
    """Steps 1-3: the entries appended; the new abstract word made the `abstract` of its actions."""
    raw = json.loads((ROOT / 'data' / 'lexicon.json').read_text())
    raw = copy.deepcopy(raw)
    raw['tools'] += EXTENSION['tools']
    raw['actions'] += EXTENSION['actions']
    raw['abstract_words'] += EXTENSION['abstract_words']
    for action in raw['actions']:
        if action['name'] in EXTENSION['ground_on_new_abstract_word']:
            action['abstract'] = EXTENSION['abstract_words'][0]
    return raw


@pytest.fixture(scope='module')
def trained(tmp_path_factory):
    work = tmp_path_factory.mktemp('new-word')
    lexicon = work / 'my_lexicon.json'
    lexicon.write_text(json.dumps(extended_lexicon(), indent=1))
    dataset = work / 'my_dataset.json'
    run = lambda *cmd: subprocess.run([str(c) for c in cmd], cwd=ROOT, check=True, capture_output=True, text=True)
    run('bash', ROOT / 'scripts' / 'make_dataset.sh', '--lexicon', lexicon, '--output', dataset, '--figure', '')  # 4
    runs = work / 'runs' / 'mine'
    run(VENV / 'grounding_train', '--preset', 'default', '--data', dataset, '--out', runs,           # 5
        '--seeds', '3', '--max-epochs', '3000', '--quiet')
    run(VENV / 'grounding_evaluate', runs)                                                          # 6
    return {'lexicon': lexicon, 'dataset': dataset, 'run': runs, 'work': work}


def test_the_new_words_are_trained_and_evaluated(trained):
    data = load_dataset(trained['dataset'])
    lay = Layout.of(data)
    base = load_lexicon(ROOT / 'data' / 'lexicon.json')
    assert lay.n_action == len(base.action_words) + 2 and lay.n_object == len(base.object_words) + 1
    commands = {(s['action_word'], s['object_word']): s['action'] for s in data['sequences'] if s['stage'] > 1}
    assert commands[('TAP', 'MALLET')] == 'TAP' and commands[('STRIKE', 'MALLET')] == 'TAP'
    assert commands[('STRIKE', 'HAMMER')] == 'HIT' and commands[('STRIKE', 'STONE')] == 'POUND'
    evaluation = json.loads((trained['run'] / 'evaluation.json').read_text())
    assert (trained['run'] / 'report.md').is_file()
    names = evaluation['fig4']['iterative']['rows']
    assert 'TAP MALLET' in names


@pytest.mark.graph
def test_the_live_graph_executes_the_new_command(trained, ros_env, ros_context):
    model = trained['work'] / 'my_model.yaml'                                                       # 7
    model.write_text(yaml.safe_dump({
        '/**/icub_bridge': {'ros__parameters': {'lexicon_path': str(trained['lexicon'])}},
        '/**/grounding_net': {'ros__parameters': {'checkpoint': str(trained['run'] / 'best.pt'),
                                                  'dataset': str(trained['dataset'])}}}))
    env = dict(ros_env, ICUB_LEXICON=str(trained['lexicon']))
    layered = ['--params-file', str(model)]
    graph = LiveGraph(env, trained['run'] / 'best.pt', trained['work'] / 'logs',
                      extra_args={'icub_bridge': layered, 'grounding_net': layered})
    try:
        graph.wait_until_up()
        features = load_dataset(trained['dataset'])['features']['MALLET']
        graph.place('MALLET', features)
        statuses = graph.say('TAP MALLET')
        assert statuses[0]['state'] == 'accepted' and statuses[-1]['state'] == 'done', statuses
        assert statuses[-1]['nearest_action'] == 'TAP', statuses[-1]['dtw']
    finally:
        graph.close()
