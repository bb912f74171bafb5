"""Teaching the live graph a word (word_teacher, run_graph.sh --teach): refused requests change
nothing; a taught word is used at once, by the grounding node that never restarted; undo goes
back; a lesson interrupted by a command, or by the teacher's death, leaves the running model as it was."""
import json
import signal
import time

import numpy as np
import pytest
from livegraph import LiveGraph, default_checkpoint
from rosgraph import ROOT, wait_for

from grounding_lab.checkpoint import read
from grounding_lab.data import load_dataset
from word_teacher import lesson
from word_teacher.demonstration import Recorded, plan
from word_teacher.request import check_words, parse_request

pytestmark = pytest.mark.graph
FEATURES = load_dataset(ROOT / 'data' / 'dataset_v1.json')['features']
TAP = {'word': 'TAP', 'tool': 'HAMMER', 'target': [-0.26, 0.14, 0.03]}


def files(checkpoint):
    return {p.name: p.read_bytes() for p in checkpoint.parent.iterdir()}


@pytest.fixture
def graph(ros_env, ros_context, tmp_path):
    checkpoint = tmp_path / 'taught' / 'model.pt'
    lesson.prepare(checkpoint, default_checkpoint())
    live = LiveGraph(ros_env, checkpoint, tmp_path / 'logs', teach=True)
    live.checkpoint = checkpoint
    try:
        live.wait_until_up()
        yield live
    finally:
        live.close()


def teach(graph, request, timeout=120.0):
    seen = []
    final = graph.client.teach(request, timeout, seen.append)
    assert final is not None, f'no outcome for {request}: {seen}\n' + graph.logs()
    return final, seen


def done_as(graph, command):
    """The done status of `command`, the tool placed afresh first: a command moves the tool it
    grasps, and the detector may then see another (the live tests' rule)."""
    tool = command.split()[-1]
    graph.place(tool, FEATURES[tool])
    statuses = graph.say(command)
    assert statuses[-1]['state'] == 'done', statuses
    return statuses[-1]


def test_a_word_taught_live_is_used_at_once_and_undo_takes_it_back(graph):
    before = files(graph.checkpoint)
    pid = graph.graph.pid_of('grounding_net')
    graph.place('KNIFE', FEATURES['KNIFE'])
    for request, reason in (({**TAP, 'word': 'CHOP'}, 'already a word'),
                            ({**TAP, 'iterative': True}, '"USE HAMMER" already names HIT'),
                            (TAP, 'HAMMER is not in view'),
                            ({**TAP, 'target': [-0.7, 0.5, 0.4]}, 'out of reach')):
        final, _ = teach(graph, request)
        assert final['state'] == 'refused' and reason in final['reason'], final
    assert files(graph.checkpoint) == before                     # a refusal changed nothing

    graph.place('HAMMER', FEATURES['HAMMER'])
    old = done_as(graph, 'USE HAMMER')
    graph.place('HAMMER', FEATURES['HAMMER'])   # the command grasped it: it may have moved out of view
    started = time.monotonic()
    final, seen = teach(graph, TAP)
    assert final['state'] == 'taught', (final, seen, graph.logs())
    first_use = done_as(graph, 'TAP HAMMER')
    to_first_use = time.monotonic() - started
    assert [s['step'] for s in seen if s['state'] == 'demonstrating'] == list(range(13))
    assert any(s['state'] == 'learning' for s in seen)
    assert first_use['model'] == final['model'] != old['model']
    assert first_use['nearest_action'] == 'TAP', first_use
    assert done_as(graph, 'MAKE HAMMER')['nearest_action'] == 'TAP'
    assert done_as(graph, 'USE HAMMER')['nearest_action'] == 'HIT'   # the old word as before
    assert graph.graph.pid_of('grounding_net') == pid                  # no restart
    print(f'teach -> first use: {to_first_use:.1f} s')

    # A second word, shown as a joint trajectory (what a user publishes) rather than a target.
    graph.place('KNIFE', FEATURES['KNIFE'])
    final = graph.client.teach({'word': 'WAVE', 'tool': 'KNIFE', 'trajectory': True}, 120.0,
                                  trajectory=wave_trajectory())
    assert final and final['state'] == 'taught', (final, graph.logs())
    assert done_as(graph, 'WAVE KNIFE')['nearest_action'] == 'WAVE'
    assert done_as(graph, 'TAP HAMMER')['nearest_action'] == 'TAP'

    undone, _ = teach(graph, {'undo': True})
    assert undone['state'] == 'undone' and undone['model'] == first_use['model'], undone
    assert graph.say('WAVE KNIFE')[-1]['state'] == 'rejected'
    again, _ = teach(graph, {'undo': True})
    assert again['state'] == 'refused' and 'no earlier model' in again['reason'], again


def wave_trajectory():
    """A JointTrajectory through the path of a target no action has, one point a step."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from icub_sim.robot import ARM_JOINTS
    lexicon = load_dataset(ROOT / 'data' / 'dataset_v1.json')['lexicon']
    request = check_words(parse_request(json.dumps({**TAP, 'word': 'WAVE', 'tool': 'KNIFE',
                                                    'target': [-0.23, 0.18, 0.07]})), lexicon)
    shown = plan(request, lexicon, [-10.0] * 7, [10.0] * 7, 'iCubGazeboV2_7')
    msg = JointTrajectory(joint_names=list(ARM_JOINTS))
    for k, q in enumerate(shown.setpoints, start=1):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in q],
                                               time_from_start=Duration(sec=0, nanosec=k * 100_000_000)))
    return msg


def test_an_interrupted_lesson_leaves_the_old_model_serving(graph):
    graph.place('HAMMER', FEATURES['HAMMER'])
    before = files(graph.checkpoint)
    old = done_as(graph, 'USE HAMMER')

    # A command said while the arm is being shown the word: two writers of the arm, refused.
    said = []

    def say_when_demonstrating(status):
        if status['state'] == 'demonstrating' and status['step'] == 3 and not said:
            said.append(graph.send('USE HAMMER'))
    graph.place('HAMMER', FEATURES['HAMMER'])
    final = graph.client.teach(TAP, 60.0, say_when_demonstrating)
    assert final and final['state'] == 'refused' and 'a command started' in final['reason'], final
    graph.wait_final('USE HAMMER', said[0])
    assert files(graph.checkpoint) == before

    # A teacher killed while it learns: the running model is untouched.
    graph.place('HAMMER', FEATURES['HAMMER'])
    teacher = graph.graph.processes['word_teacher']
    phases = []

    def kill_when_learning(status):
        phases.append(status['state'])
        if status['state'] == 'learning' and teacher.alive():
            teacher.signal(signal.SIGKILL)
    graph.client.teach(TAP, 20.0, kill_when_learning)   # no outcome: it died
    assert wait_for(lambda: not teacher.alive(), 10) and 'learning' in phases, phases
    assert files(graph.checkpoint).keys() - before.keys() <= {'model.tmp.pt', 'model.tmp.dataset.json',
                                                             'model.tmp.npz'}
    assert {n: b for n, b in files(graph.checkpoint).items() if n in before} == before
    time.sleep(2.5)                                       # two polls of the grounding node
    kept = done_as(graph, 'USE HAMMER')
    assert kept['model'] == old['model'] and graph.say('TAP HAMMER')[-1]['state'] == 'rejected'


def test_a_taught_model_on_disk_starts_the_graph_later_with_its_words(ros_env, ros_context, tmp_path):
    """What run_graph.sh --teach (or --checkpoint DIR/model.pt) starts from after a lesson: the
    grown model with its data set beside it."""
    checkpoint = tmp_path / 'taught' / 'model.pt'
    lesson.prepare(checkpoint, default_checkpoint())
    dataset = load_dataset(ROOT / 'data' / 'dataset_v1.json')
    request = check_words(parse_request(json.dumps(TAP)), dataset['lexicon'])
    blob = read(checkpoint)
    shown = plan(request, dataset['lexicon'], blob['normalisation']['lower'], blob['normalisation']['upper'],
                 'iCubGazeboV2_7')
    recorded = Recorded(np.vstack([shown.home, shown.setpoints]), np.arange(13) * 0.3,
                        np.array(FEATURES['HAMMER']))
    grown = lesson.grown_dataset(dataset, shown, recorded)
    lesson.install(checkpoint, lesson.learn(blob, grown, 'TAP', 'best'), grown)
    graph = LiveGraph(ros_env, checkpoint, tmp_path / 'logs')
    try:
        graph.wait_until_up()
        assert done_as(graph, 'TAP HAMMER')['nearest_action'] == 'TAP'
        assert done_as(graph, 'USE KNIFE')['nearest_action'] == 'CHOP'
    finally:
        graph.close()
