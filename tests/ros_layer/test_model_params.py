"""A model's params file (config/many_to_many.yaml, for scripts/run_graph.sh and demo.sh
--model) gives every node that reads the lexicon or the data set the model's own: one lexicon
for the bridge, the detector and the viewer, the network's data set made from it, the viewer
drawing that data set's trajectories. Pure: reads the files, starts nothing (the keys against
the nodes' declarations: test_graph_config.py)."""
import json

import pytest
from rosgraph import ROOT

from grounding_lab.data import load_dataset
from icub_ros.graph import load_params

LEXICON_READERS = ('icub_bridge', 'object_detector', 'icub_viewer')
# graph.yaml is every graph's; real_icub.yaml chooses the robot, not a model.
MODEL_FILES = [f for f in sorted((ROOT / 'config').glob('*.yaml')) if f.name not in ('graph.yaml', 'real_icub.yaml')]


@pytest.mark.parametrize('path', MODEL_FILES, ids=lambda p: p.name)
def test_every_lexicon_reader_gets_the_lexicon_the_models_data_set_was_made_from(path):
    sections = load_params(path)
    missing = [node for node in LEXICON_READERS if 'lexicon_path' not in sections.get(node, {})]
    assert not missing, f'{path.name}: no lexicon_path for {missing} (they would read the paper lexicon)'
    lexicons = {sections[node]['lexicon_path'] for node in LEXICON_READERS}
    assert len(lexicons) == 1, f'{path.name}: the nodes read different lexicons {lexicons}'
    net = sections['grounding_net']
    dataset = load_dataset(ROOT / net['dataset'])
    assert dataset['lexicon'] == json.loads((ROOT / lexicons.pop()).read_text())
    assert sections['icub_viewer']['dataset'] == net['dataset']
    assert (ROOT / net['checkpoint']).is_file()
