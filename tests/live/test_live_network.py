"""The live stepping core against the trained network's own rollout."""
import numpy as np
import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT

from grounding_lab.data import load_dataset
from grounding_net.live import LiveNetwork
from grounding_net.verbal_command import VerbalCommand

DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')


@pytest.fixture(scope='module')
def live():
    return LiveNetwork.from_files(default_checkpoint(), DATASET)


def test_numpy_step_equals_the_torch_network(live):
    from grounding_lab import checkpoint  # torch, here only: the node itself never imports it
    torch_net, _, _, _ = checkpoint.load(default_checkpoint())
    rng = np.random.default_rng(0)
    command = VerbalCommand('USE', 'KNIFE')
    execution = live.start(command, DATASET['features']['KNIFE'])
    joints = live.home
    for _ in range(12):
        state = execution.state.copy()
        setpoint = live.advance(execution, joints)
        onehot = lambda words, w: np.eye(len(words))[list(words).index(w)]
        out, _ = torch_net.step(onehot(live.action_words, 'USE'), live.normalise(joints),
                                onehot(live.object_words, 'KNIFE'), np.asarray(DATASET['features']['KNIFE']), state)
        assert np.allclose(setpoint, live.denormalise(out.numpy()[26:33]), atol=1e-9)
        joints = setpoint + rng.normal(0, 0.01, 7)


def test_normalisation_round_trip(live):
    q = live.home + 0.1
    assert np.allclose(live.denormalise(live.normalise(q)), q)


def test_finish_reports_the_nearest_trained_action(live):
    execution = live.start(VerbalCommand('CHOP', 'KNIFE'), DATASET['features']['KNIFE'])
    chop = next(np.array(s['joints_rad']) for s in DATASET['sequences'] if s['action'] == 'CHOP')
    for row in chop[:12]:
        live.advance(execution, row)
    summary = live.finish(execution, chop[12])
    assert summary['nearest_action'] == 'CHOP' and summary['dtw_to_nearest'] < 1e-6
    assert len(summary['executed_rad']) == 13
