"""A command the network never heard, live: models/held_out.pt (config/held_out.yaml)
was trained without "USE KNIFE". Offline, its shipped seed's closed-loop movement for that command is
scored by DTW against the recorded actions; live, the graph executes the command with the KNIFE in
view, and the executed action must be the one the offline evaluation gives."""
import numpy as np
import pytest
import yaml
from livegraph import LiveGraph
from rosgraph import ROOT

from grounding_lab import checkpoint as checkpoint_io
from grounding_lab import dtw, numpy_net
from grounding_lab.data import load_dataset

MODEL_PARAMS = ROOT / 'config' / 'held_out.yaml'
PARAMS = yaml.safe_load(MODEL_PARAMS.read_text())['/**/grounding_net']['ros__parameters']
CHECKPOINT, DATASET = ROOT / PARAMS['checkpoint'], load_dataset(ROOT / PARAMS['dataset'])
REFERENCES = {s['action']: np.asarray(s['joints_rad']) for s in DATASET['sequences'] if s['stage'] == 2}


def held_out():
    return checkpoint_io.read(CHECKPOINT, DATASET['lexicon'])['extra']['held_out']


def offline(command):
    """The shipped seed's nearest recorded action for `command`, closed loop in numpy from home."""
    net = numpy_net.load(CHECKPOINT, lexicon_sha256=DATASET['lexicon_sha256'])
    word, tool = command.split()
    seq = next(s for s in DATASET['sequences'] if s['stage'] == 3 and s['action_word'] == word
               and s['object_word'] == tool)
    lay = net.layout
    x = np.zeros(lay.n_in)
    x[lay.in_action.start + DATASET['action_words'].index(word)] = 1.0
    x[lay.in_object.start + DATASET['object_words'].index(tool)] = 1.0
    x[lay.in_features] = DATASET['features'][tool]
    home = np.mean([q[0] for q in REFERENCES.values()], axis=0)
    from grounding_lab.data import denormalise, normalise
    joints, state, rows = normalise(home, net.lower, net.upper), np.full(lay.n_joint, 0.5), [home]
    for _ in range(12):
        x[lay.in_joints], x[lay.in_state] = joints, state
        y, _ = net.step(x)
        state = joints = y[lay.out_joints]
        rows.append(denormalise(joints, net.lower, net.upper))
    d = {a: dtw.distance(np.array(rows), q) for a, q in REFERENCES.items()}
    return min(d, key=d.get), seq['action']


def test_the_shipped_model_never_heard_the_command():
    commands = held_out()
    assert commands == ['USE KNIFE']
    nearest, expected = offline(commands[0])
    assert nearest == expected, f"offline the shipped seed makes {nearest} for {commands[0]}, not {expected}"


@pytest.fixture(scope='module')
def live(ros_env, ros_context, tmp_path_factory):
    layered = ['--params-file', str(MODEL_PARAMS)]
    graph = LiveGraph(ros_env, CHECKPOINT, tmp_path_factory.mktemp('held-out-logs'),
                      extra_args={'icub_bridge': layered,
                                  'grounding_net': layered + ['-p', f'checkpoint:={CHECKPOINT}']})
    try:
        graph.wait_until_up()
        graph.place('KNIFE', DATASET['features']['KNIFE'])
        yield graph
    finally:
        graph.close()


@pytest.mark.graph
def test_the_never_heard_command_live_matches_offline(live):
    command = held_out()[0]
    nearest, _ = offline(command)
    statuses = live.say(command)
    assert statuses[0]['state'] == 'accepted' and statuses[-1]['state'] == 'done', statuses
    assert statuses[-1]['nearest_action'] == nearest, statuses[-1]['dtw']
