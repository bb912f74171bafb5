"""The teaching node's rules without ROS (word_teacher.request, demonstration, lesson): what a
request may ask, the demonstration's path and its recording, the grown model and its files."""
import json
import re
import shutil

import numpy as np
import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT

from grounding_lab import numpy_net
from grounding_lab.checkpoint import read
from grounding_lab.data import load_dataset
from grounding_net.swap import load_checked
from icub_sim.features import FEATURE_COUNT
from icub_sim.robot import ARM_JOINTS
from word_teacher import lesson
from word_teacher.demonstration import Demonstration, DemoTimes, Recorded, plan
from word_teacher.request import TeachError, TeachRequest, UndoRequest, check_words, parse_request

DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
LEXICON = DATASET['lexicon']
MODEL = 'iCubGazeboV2_7'
TAP = {'word': 'tap', 'tool': 'hammer', 'target': [-0.26, 0.14, 0.03]}


def request(**changes) -> TeachRequest:
    return parse_request(json.dumps({**TAP, **changes}))


@pytest.fixture(scope='module')
def blob():
    return read(default_checkpoint())


@pytest.fixture(scope='module')
def tap_plan(blob):
    n = blob['normalisation']
    return plan(check_words(request(), LEXICON), LEXICON, n['lower'], n['upper'], MODEL)


# --- requests --------------------------------------------------------------------------------

def test_a_request_is_read_in_upper_case_and_undo_is_its_own_request():
    assert request() == TeachRequest('TAP', 'HAMMER', (-0.26, 0.14, 0.03), False, None)
    assert request(iterative=True, abstract='strike').abstract == 'STRIKE'
    assert parse_request('{"undo": true}') == UndoRequest()


@pytest.mark.parametrize('text, names', [
    ('TAP HAMMER', 'not JSON'),
    ('[1, 2]', 'JSON object'),
    (json.dumps({**TAP, 'target': [0, 0]}), '"target"'),
    (json.dumps({**TAP, 'target': [0, 0, float('nan')]}), '"target"'),
    (json.dumps({**TAP, 'iterative': 'yes'}), '"iterative"'),
    (json.dumps({**TAP, 'word': 'TAP 2'}), '"word"'),
    (json.dumps({**TAP, 'colour': 'red'}), 'colour'),
    (json.dumps({**TAP, 'abstract': 'TAP'}), 'own abstract word'),
    ('x' * 3000, 'at most'),
])
def test_a_malformed_request_is_one_line_naming_the_problem(text, names):
    with pytest.raises(TeachError, match=names) as err:
        parse_request(text)
    assert '\n' not in str(err.value)


def test_the_abstract_word_defaults_to_the_one_the_lexicon_gives_actions_alike():
    assert check_words(request(), LEXICON).abstract == 'MAKE'      # every single action is MAKE's
    assert check_words(request(word='THUMP', tool='STONE', iterative=False), LEXICON).abstract == 'MAKE'


@pytest.mark.parametrize('changes, names', [
    ({'word': 'CHOP'}, 'CHOP is already a word of the lexicon (an action)'),
    ({'word': 'use'}, 'already a word of the lexicon (an abstract word)'),
    ({'word': 'KNIFE'}, 'already a word of the lexicon (a tool)'),
    ({'tool': 'SPOON'}, 'no tool SPOON'),
    ({'iterative': True}, '"USE HAMMER" already names HIT'),
    ({'abstract': 'KNIFE'}, 'not an abstract word'),
])
def test_a_word_the_lexicon_cannot_take_is_refused(changes, names):
    with pytest.raises(TeachError, match=re.escape(names)):
        check_words(request(**changes), LEXICON)


# --- the demonstration -------------------------------------------------------------------------

def test_the_path_starts_at_home_reaches_the_target_and_comes_back(tap_plan):
    assert tap_plan.setpoints.shape == (12, len(ARM_JOINTS))
    assert tap_plan.duration_s == pytest.approx(1.5)           # one cycle: not iterative
    assert np.allclose(tap_plan.setpoints[-1], tap_plan.home)
    hand = tap_plan.hand_positions
    reach = np.linalg.norm(hand - np.array(TAP['target']), axis=1)
    assert reach.min() < 0.005 and reach[0] > 0.02
    home = next(s for s in DATASET['sequences'] if s['stage'] == 2)['joints_rad'][0]
    assert np.allclose(tap_plan.home, home, atol=5e-3)   # where every trained sequence starts (the sag aside)


def test_a_target_out_of_reach_is_refused_before_the_arm_moves(blob):
    n = blob['normalisation']
    with pytest.raises(TeachError, match='out of reach'):
        plan(check_words(request(target=[-0.6, 0.4, 0.3]), LEXICON), LEXICON, n['lower'], n['upper'], MODEL)


def test_a_path_outside_the_models_joint_range_is_refused(blob):
    upper = np.array(blob['normalisation']['upper'])
    upper[3] = -10.0   # no elbow angle fits
    with pytest.raises(TeachError, match="the model's joint range: r_elbow"):
        plan(check_words(request(), LEXICON), LEXICON, blob['normalisation']['lower'], upper, MODEL)


def walk(demo: Demonstration, features, lag=0.0, drop_tool_at=None, period=0.05):
    """The demonstration against an arm that reaches each set-point `lag` s after it is sent."""
    now, arm, target, sent, sent_at = 0.0, demo.plan.home + 0.1, None, [], None
    while now < 60:
        if target is not None and now - sent_at >= lag:
            arm = target
        seen = None if drop_tool_at is not None and len(sent) >= drop_tool_at else features
        effect = demo.tick(now, arm, now, seen, now)
        if effect and effect[0] == 'done':
            return effect[1], sent
        if effect:
            target, sent_at = effect[1], now
            sent.append(target)
        now += period
    raise AssertionError('the demonstration did not finish')


def test_the_demonstration_sends_home_then_each_step_and_records_what_the_arm_measured(tap_plan):
    tool = np.array(DATASET['features']['HAMMER'])
    recorded, sent = walk(Demonstration(tap_plan, tool, DemoTimes(step_period=0.3)), tool, lag=0.1)
    assert len(sent) == 13 and np.allclose(sent[0], tap_plan.home)
    assert np.allclose(sent[1:], tap_plan.setpoints)
    assert recorded.joints_rad.shape == (13, len(ARM_JOINTS))
    assert np.allclose(recorded.joints_rad[1:], tap_plan.setpoints)   # the arm was there when read
    assert np.all(np.diff(recorded.sample_times_s) >= 0.3 - 1e-9)       # one step period apart at least
    assert np.allclose(recorded.features, tool)


def test_no_tool_in_view_or_the_tool_taken_away_refuses_the_demonstration(tap_plan):
    hammer, knife = np.array(DATASET['features']['HAMMER']), np.array(DATASET['features']['KNIFE'])
    with pytest.raises(TeachError, match='HAMMER is not in view'):
        walk(Demonstration(tap_plan, hammer), knife)
    with pytest.raises(TeachError, match='left the view'):
        walk(Demonstration(tap_plan, hammer), hammer, drop_tool_at=5)


# --- the lesson ---------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def learned(blob, tap_plan):
    recorded = Recorded(np.vstack([tap_plan.home, tap_plan.setpoints]), np.arange(13) * 0.3,
                        np.array(DATASET['features']['HAMMER']))
    grown = lesson.grown_dataset(DATASET, tap_plan, recorded)
    seen = []
    return grown, lesson.learn(blob, grown, 'TAP', 'best', lambda *p: seen.append(p)), seen


def test_the_grown_data_set_adds_the_words_stage_ii_and_iii_sequences_and_loads(learned, tmp_path):
    grown, _, _ = learned
    path = tmp_path / 'grown.json'
    path.write_text(json.dumps(grown))
    loaded = load_dataset(path)
    new = [s for s in loaded['sequences'] if s['action'] == 'TAP']
    assert [(s['stage'], s['action_word'], s['object_word']) for s in new] == [(2, 'TAP', 'HAMMER'),
                                                                              (3, 'MAKE', 'HAMMER')]
    assert loaded['action_words'][:13] == DATASET['action_words'][:12] + ['TAP']
    assert len(loaded['sequences']) == len(DATASET['sequences']) + 2


def test_learning_grows_the_units_keeps_one_seed_and_reports_progress(learned, blob):
    grown, result, seen = learned
    assert result.converged and result.mse <= blob['config']['mse_threshold']
    stages = result.blob['stages']
    assert len(stages) == len(blob['stages']) + 1                  # stage IV after I-III
    assert stages[-1]['w_in'].shape[1] == blob['stages'][-1]['w_in'].shape[1] + 1  # one input unit: TAP
    assert result.blob['seeds'] == [blob['best_seed']] and result.blob['extra']['taught'] == ['TAP']
    assert seen and result.epochs <= seen[-1][0] <= result.epochs + 50   # counted in chunks of 50
    assert seen[-1][1] == blob['config']['max_epochs'] * lesson.ROUNDS
    assert (result.right, result.of) == (26, 26)                  # the 24 trained commands and TAP's two
    errors = [p[3] for p in seen]
    assert errors[-1] < errors[0] and errors[-1] == pytest.approx(result.mse, rel=0.05)


def test_a_lesson_learns_on_while_a_command_is_wrong_and_keeps_its_best_round(blob, learned, monkeypatch):
    grown, _, _ = learned
    calls = []

    def one_wrong_then(right_after):
        def check(*_):
            calls.append(len(calls))
            right = np.ones(26, bool)
            right[0] = len(calls) > right_after
            return right
        return check
    monkeypatch.setattr(lesson, 'commands_right', one_wrong_then(2))       # right from the third round on
    result = lesson.learn(blob, grown, 'TAP', 'best')
    rounds = result.blob['extra']['stage_iv']['rounds']
    assert len(calls) == 3 and result.right == 26 and result.blob['extra']['stage_iv']['chosen_round'] == 2
    first = rounds[0]['mse_threshold']
    assert [r['mse_threshold'] for r in rounds] == pytest.approx([first, first / 2, first / 4])
    assert result.epochs == sum(r['epochs'] for r in rounds)

    calls.clear()
    monkeypatch.setattr(lesson, 'commands_right', one_wrong_then(99))      # never all right: the first of the best
    result = lesson.learn(blob, grown, 'TAP', 'best')
    assert len(calls) == lesson.ROUNDS and result.right == 25 and result.blob['extra']['stage_iv']['chosen_round'] == 0

    calls.clear()
    result = lesson.learn(blob, grown, 'TAP', 'best', rehearsal=False)    # the null: one round, unchecked
    assert calls == [] and result.right is None and len(result.blob['extra']['stage_iv']['rounds']) == 1


def test_install_renames_a_model_the_grounding_node_takes_and_undo_brings_the_old_one_back(learned, tmp_path):
    grown, result, _ = learned
    checkpoint = tmp_path / 'model.pt'
    assert lesson.prepare(checkpoint, default_checkpoint()) and not lesson.prepare(checkpoint, default_checkpoint())
    before = numpy_net.weights_path(checkpoint).read_bytes()
    lesson.install(checkpoint, result, grown)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        'model.dataset.json', 'model.npz', 'model.previous.npz', 'model.previous.pt', 'model.pt']
    live = load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
    assert 'TAP' in live.action_words and lesson.taught_words(checkpoint) == ['TAP']
    lesson.undo(checkpoint)
    assert numpy_net.weights_path(checkpoint).read_bytes() == before
    assert not lesson.carried(checkpoint).exists() and lesson.taught_words(checkpoint) == []
    with pytest.raises(TeachError, match='no earlier model'):
        lesson.undo(checkpoint)


def test_a_lesson_that_dies_while_writing_leaves_the_running_model_as_it_was(learned, tmp_path, monkeypatch):
    grown, result, _ = learned
    checkpoint = tmp_path / 'model.pt'
    lesson.prepare(checkpoint, default_checkpoint())
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def dies(*_args, **_kwargs):
        raise OSError('disk full')
    monkeypatch.setattr('grounding_lab.checkpoint.export_weights', dies)
    with pytest.raises(OSError):
        lesson.install(checkpoint, result, grown)
    now = {p.name: p.read_bytes() for p in tmp_path.iterdir() if '.previous' not in p.name}
    assert now == before                                           # no .tmp left, nothing replaced
    shutil.rmtree(tmp_path)


def test_run_graph_teaches_a_copy_made_the_first_time_and_kept_after(tmp_path, monkeypatch, capsys):
    from icub_graph.model import default_model
    from icub_graph.run import teaching_copy
    monkeypatch.setenv('ICUB_TEACH_DIR', str(tmp_path))
    working = teaching_copy(default_checkpoint(), default_model())
    assert working == tmp_path / 'default' / 'model.pt'
    assert working.read_bytes() == default_checkpoint().read_bytes()
    numpy_net.weights_path(working).write_bytes(b'taught since')    # a lesson's model, say
    assert teaching_copy(default_checkpoint(), default_model()) == working
    assert numpy_net.weights_path(working).read_bytes() == b'taught since'
    assert 'teaching a copy of' in capsys.readouterr().out


# --- a joint trajectory as the demonstration ------------------------------------------------------

def test_a_trajectory_request_has_no_target_and_one_kind_of_demonstration_is_asked():
    shown = parse_request(json.dumps({'word': 'wave', 'tool': 'knife', 'trajectory': True}))
    assert shown.trajectory and shown.target is None
    for both in ({**TAP, 'trajectory': True}, {'word': 'WAVE', 'tool': 'KNIFE'}):
        with pytest.raises(TeachError, match='"target" .* or "trajectory": true, one of them'):
            parse_request(json.dumps(both))


def test_a_trajectory_is_sampled_at_the_steps_from_home_and_names_its_farthest_hand_position(blob, tap_plan):
    from word_teacher.demonstration import Planner
    n, names = blob['normalisation'], list(reversed(ARM_JOINTS))    # any joint order
    request = check_words(parse_request(json.dumps({'word': 'WAVE', 'tool': 'KNIFE', 'trajectory': True})),
                          LEXICON)
    times = np.arange(1, 13) * 0.25                                # 12 points over 3 s, none at 0
    positions = [list(reversed(q)) for q in tap_plan.setpoints]
    planner = Planner(MODEL)
    try:
        shown = planner.from_trajectory(request, LEXICON, names, times, positions, n['lower'], n['upper'])
        assert np.allclose(shown.setpoints, tap_plan.setpoints) and shown.duration_s == 3.0
        assert np.linalg.norm(np.array(shown.request.target) - TAP['target']) < 0.01
        bad = [([j for j in names if j != 'r_elbow'], times, positions, 'lacks the arm joint'),
               (names, times[::-1], positions, 'must rise'),
               (names, times[:1], positions[:1], 'at least 2 points'),
               (names, times, [p[:3] for p in positions], 'a position for each'),
               (names, times, [[9.0] * 7] * 12, 'leaves its joint limits')]
        for names_, times_, positions_, why in bad:
            with pytest.raises(TeachError, match=why):
                planner.from_trajectory(request, LEXICON, names_, times_, positions_, n['lower'], n['upper'])
    finally:
        planner.close()


def test_run_graph_starts_a_taught_checkpoint_with_the_data_set_it_carries(learned, tmp_path):
    from icub_graph.model import ensure_checkpoint
    from icub_graph.run import chosen_model
    grown, result, _ = learned
    checkpoint = tmp_path / 'model.pt'
    lesson.prepare(checkpoint, default_checkpoint())
    model, asked = chosen_model('', str(checkpoint))
    assert model.dataset != lesson.carried(checkpoint)                   # nothing taught yet: the params' data set
    lesson.install(checkpoint, result, grown)
    model, asked = chosen_model('', str(checkpoint))
    assert model.dataset == lesson.carried(checkpoint)
    assert ensure_checkpoint(asked, model.dataset) == checkpoint          # not the shipped model in its place


def test_a_model_that_cannot_grow_is_refused_before_the_arm_moves():
    """Only a Jordan net grows: a lesson on another family's checkpoint is one line, checked
    before the demonstration (the node calls check_grows first)."""
    held_out = ROOT / 'models' / 'held_out.pt'        # a transfer model
    if not held_out.is_file():
        pytest.skip('models/held_out.pt is absent')
    lesson.check_grows(read(default_checkpoint()))   # the graph's default model grows
    with pytest.raises(TeachError, match=r'^only a Jordan net grows, not a transfer model'):
        lesson.check_grows(read(held_out))
