"""One layout derived from the lexicon (grounding_lab.data.Layout): no size written twice."""
import io
import tokenize
from pathlib import Path

import numpy as np
import pytest

from grounding_lab import checkpoint, model, numpy_net
from grounding_lab.config import get_preset
from grounding_lab.data import Layout, input_vector, load_dataset, normalisation_limits, stage_sequences
from grounding_lab.patterns import build_patterns
from grounding_lab.stages import initial_weights
from icub_sim.lexicon import load_lexicon, repo_root

ROOT = repo_root()
PAPER = load_dataset(ROOT / 'data' / 'dataset_v1.json')
MANY = load_dataset(ROOT / 'data' / 'dataset_many_to_many.json')


@pytest.mark.parametrize('dataset', [PAPER, MANY], ids=['paper', 'many_to_many'])
def test_widths_and_slices_come_from_the_lexicon(dataset):
    lex = load_lexicon(ROOT / 'data' / ('lexicon.json' if dataset is PAPER else 'lexicon_many_to_many.json'))
    lay = Layout.of(dataset)
    n_words, n_tools = len(lex.actions) + len(lex.abstract_words), len(lex.tools)
    assert (lay.n_action, lay.n_object, lay.n_joint) == (n_words, n_tools, len(dataset['joint_names']))
    ins = lay.inputs
    assert [s.stop - s.start for s in ins.values()] == [n_words, lay.n_joint, n_tools, lay.n_feature, lay.n_joint]
    assert ins['state'].stop == lay.n_in and lay.outputs['features'].stop == lay.n_out
    x = input_vector(dataset, 'USE', lex.tools[-1].name, lex.tools[-1].name, lay)
    assert x[ins['action']].argmax() == dataset['action_words'].index('USE')
    assert x[ins['object']].argmax() == n_tools - 1 and x[-1] == 1.0


def test_a_many_to_many_network_is_sized_trained_and_exported_by_its_lexicon(tmp_path):
    config = get_preset('default', seeds=2, max_epochs=5, dtype='float64')
    lower, upper = normalisation_limits(MANY, config)
    pats = build_patterns(MANY, stage_sequences(MANY, (2, 3)), config, lower, upper)
    w_in, w_out = initial_weights(config, pats.layout)
    assert w_in.shape[1] == Layout.of(MANY).n_in + 1 and w_out.shape[2] == Layout.of(MANY).n_out
    assert Layout.of(MANY).n_in != Layout.of(PAPER).n_in          # 6 object words, not 12
    stages = [{"w_in": w_in.double(), "w_out": w_out.double()}] * 3
    checkpoint.save(tmp_path / 'm.pt', config, MANY, lower, upper, stages, [0, 1], 0)
    net = numpy_net.load(tmp_path / 'm.pt', lexicon_sha256=MANY['lexicon_sha256'])
    assert net.layout == Layout.of(MANY)
    y, _ = model.rollout(w_in[:1].double(), w_out[:1].double(), pats.static[:1].double(), pats.joints[:1].double(),
                         True, layout=pats.layout)
    x = pats.static[0].numpy()[:-1].copy()
    x[pats.layout.in_joints] = pats.joints[0, 0].numpy()
    x[pats.layout.in_state] = 0.5
    out, _ = net.step(x) if net.seed == 0 else (None, None)
    assert np.allclose(out, y[0, 0, 0].numpy())


# The paper lexicon's widths and slice bounds (14 action words, 12 tools, 24 commands, 56/57
# inputs, 49 outputs, 26/33 slice bounds, 132 incompatible trials). The 16 features are the
# perception's 4x4 matrix (icub_sim.features.FEATURE_COUNT), not a lexicon size.
LAYOUT_SIZES = {'14', '12', '24', '26', '33', '49', '56', '57', '132'}
NOT_SIZES = ('figsize', 's=14')          # figure inches and marker sizes


def test_no_lexicon_size_is_written_in_the_networks_code():
    """grep for the paper layout's numbers as literals (not comments or strings) in the code
    that builds, trains, evaluates and runs the network."""
    files = [ROOT / 'ros_ws/src/grounding_lab/grounding_lab' / f for f in
             ('data.py', 'patterns.py', 'bptt.py', 'model.py', 'trainer.py', 'fused.py', 'scoring.py', 'seed.py',
              'stages.py', 'stage_one.py', 'numpy_net.py', 'checkpoint.py', 'evaluate.py', 'measures.py',
              'generalisation.py', 'stage4.py')]
    files.append(ROOT / 'ros_ws/src/grounding_net/grounding_net/live.py')
    found = []
    for path in files:
        for tok in tokenize.generate_tokens(io.StringIO(Path(path).read_text()).readline):
            if tok.type == tokenize.NUMBER and tok.string in LAYOUT_SIZES and not any(n in tok.line for n in NOT_SIZES):
                found.append(f'{path.name}:{tok.start[0]}: {tok.line.strip()}')
    # STEPS = 12 is the dataset contract's time steps (checked against the file's 'steps');
    # MODEL_ID_DIGITS = 12 the length of a model's id in the statuses
    allowed = {'data.py': 'STEPS = 12', 'numpy_net.py': 'MODEL_ID_DIGITS = 12'}
    found = [f for f in found if not any(f.startswith(name) and line in f for name, line in allowed.items())]
    assert not found, '\n'.join(found)
