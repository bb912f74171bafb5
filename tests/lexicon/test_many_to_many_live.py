"""The many-to-many model live: with the KNIFE in view, "USE KNIFE" and
"MAKE KNIFE" are different movements, each nearest its own target (CHOP, SLICE), and so are
"CHOP KNIFE" and "SLICE KNIFE", which differ only in the action word. The graph runs as
scripts/run_graph.sh --model config/many_to_many.yaml runs it (that file layered on
config/graph.yaml)."""
import numpy as np
import pytest
import yaml
from livegraph import LiveGraph
from rosgraph import ROOT

from grounding_lab import checkpoint as checkpoint_io
from grounding_lab.data import load_dataset

pytestmark = pytest.mark.graph
MODEL_PARAMS = ROOT / 'config' / 'many_to_many.yaml'
PARAMS = yaml.safe_load(MODEL_PARAMS.read_text())['/**/grounding_net']['ros__parameters']
CHECKPOINT, DATASET = ROOT / PARAMS['checkpoint'], load_dataset(ROOT / PARAMS['dataset'])
EXPECTED = {s['action_word']: s['action'] for s in DATASET['sequences'] if s['stage'] > 1 and s['tool'] == 'KNIFE'}


@pytest.fixture(scope='module')
def live(ros_env, ros_context, tmp_path_factory):
    checkpoint_io.read(CHECKPOINT, DATASET['lexicon'])    # a clear failure if it is stale or missing
    layered = ['--params-file', str(MODEL_PARAMS)]
    graph = LiveGraph(ros_env, CHECKPOINT, tmp_path_factory.mktemp('m2m-logs'),
                      extra_args={'icub_bridge': layered,
                                  'grounding_net': layered + ['-p', f'checkpoint:={CHECKPOINT}']})
    try:
        graph.wait_until_up()
        graph.place('KNIFE', DATASET['features']['KNIFE'])
        yield graph
    finally:
        graph.close()


def executed(live, text):
    statuses = live.say(text)
    assert statuses[0]['state'] == 'accepted' and statuses[-1]['state'] == 'done', statuses
    return statuses[-1]


@pytest.mark.parametrize('first, second', [('USE', 'MAKE'), ('CHOP', 'SLICE')])
def test_the_words_choose_the_action_for_the_same_tool(live, first, second):
    assert EXPECTED[first] != EXPECTED[second]          # the lexicon gives the KNIFE two actions
    a = executed(live, f'{first} KNIFE')
    live.still_for(0.5)
    b = executed(live, f'{second} KNIFE')
    assert a['nearest_action'] == EXPECTED[first], a['dtw']
    assert b['nearest_action'] == EXPECTED[second], b['dtw']
    # different movements: each executed trajectory is nearer its own target than the other's
    assert a['dtw'][EXPECTED[first]] < a['dtw'][EXPECTED[second]]
    assert b['dtw'][EXPECTED[second]] < b['dtw'][EXPECTED[first]]
    assert np.abs(np.array(a['executed_rad']) - np.array(b['executed_rad'])).max() > 0.05
