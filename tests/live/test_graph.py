"""System tests of the live graph: the paper's behaviours executed on the simulated robot."""
import os

import numpy as np
import pytest
from livegraph import LiveGraph, default_checkpoint
from rosgraph import ROOT, NodeProcess, child_pids, realtime_permitted, thread_policies, wait_for

from grounding_lab import checkpoint as checkpoint_io
from grounding_lab.data import load_dataset
from icub_ros.graph import params_file
from icub_ros.realtime import PRIORITY_VARIABLE, SUGGESTED_PRIORITY
from icub_sim.lexicon import load_lexicon

pytestmark = pytest.mark.graph
LEXICON = load_lexicon()
DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
FEATURES = DATASET['features']
TRAINED = [(s['action_word'], s['object_word'], s['action']) for s in DATASET['sequences'] if s['stage'] in (2, 3)]


@pytest.fixture(scope='module')
def live(ros_env, ros_context, tmp_path_factory):
    path = default_checkpoint()
    checkpoint_io.read(path, DATASET['lexicon'])  # a clear failure here if it is stale or missing
    graph = LiveGraph(ros_env, path, tmp_path_factory.mktemp('graph-logs'))
    try:
        graph.wait_until_up()
        yield graph
    finally:
        graph.close()


def expect_done(statuses):
    assert statuses[0]['state'] == 'accepted', statuses
    assert statuses[-1]['state'] == 'done', statuses
    return statuses[-1]


@pytest.mark.parametrize('action_word, object_word, action', TRAINED,
                         ids=[f'{a}-{o}' for a, o, _ in TRAINED])
def test_trained_command_executes_its_action(live, action_word, object_word, action):
    live.place(object_word, FEATURES[object_word])
    statuses = live.say(f'{action_word} {object_word}')
    done = expect_done(statuses)
    assert statuses[0]['grip'] == ('power' if LEXICON.tool(object_word).is_big else 'precision')
    executing = [s for s in statuses if s['state'] == 'executing']
    assert [s['step'] for s in executing] == list(range(1, 13))
    offline = offline_summary(default_checkpoint(), f'{action_word} {object_word}', object_word)['dtw']
    assert min(offline, key=offline.get) == action, offline   # the shipped model knows it offline
    first, second = sorted(offline, key=offline.get)[:2]
    if margin(offline, first, second) < TIE_MARGIN:
        # Offline the movement lies between two actions (MAKE SLICER: SLICE 0.846, CHOP 0.868):
        # live tracking decides which is nearer, so either of the two is the same movement.
        assert done['nearest_action'] in (first, second), (done['dtw'], offline)
    else:
        assert done['nearest_action'] == action, (done['dtw'], offline)


@pytest.mark.parametrize('text, fragment', [
    ('FLY KITE', 'unknown words FLY, KITE'),
    ('', 'empty command'),
    ('USE', 'got 1'),
    ('USE KNIFE HAMMER', 'got 3'),
])
def test_bad_command_is_rejected_and_the_arm_stays_still(live, text, fragment):
    live.place('KNIFE', FEATURES['KNIFE'])
    live.still_for(0.5)  # let the arm settle from the previous command
    statuses = live.say(text, timeout=10)
    assert [s['state'] for s in statuses] == ['rejected']
    assert fragment in statuses[0]['reason']
    assert live.still_for(1.0) < 0.01
    assert live.alive()


def test_command_without_a_tool_in_view_is_rejected(live):
    live.place('NONE', None)
    statuses = live.say('USE KNIFE', timeout=10)
    assert [s['state'] for s in statuses] == ['rejected']
    assert 'no tool in view' in statuses[0]['reason']
    assert live.still_for(1.0) < 0.01


def test_command_while_busy_is_rejected_and_the_first_finishes(live):
    live.place('KNIFE', FEATURES['KNIFE'])
    first_since = live.send('USE KNIFE')
    live.wait_for_state('USE KNIFE', first_since, 'executing')
    second = live.say('CHOP KNIFE', timeout=10)
    assert [s['state'] for s in second] == ['rejected'] and 'busy' in second[0]['reason']
    first = live.wait_final('USE KNIFE', first_since)
    assert first[-1]['state'] == 'done' and first[-1]['nearest_action'] == 'CHOP'


def offline_summary(path, text, tool):
    """What the evaluation computes: the network's own closed-loop rollout, compared by DTW."""
    from grounding_net.live import LiveNetwork
    from grounding_net.verbal_command import parse_command
    live = LiveNetwork.from_files(path, DATASET)
    command = parse_command(text, live.action_words, live.object_words)
    execution = live.start(command, FEATURES[tool])
    joints = live.home
    for _ in range(execution.steps):
        joints = live.advance(execution, joints)
    return live.finish(execution, joints)


INCOMPATIBLE = [('USE HAMMER', 'KNIFE', 'HIT'), ('CHOP HAMMER', 'KNIFE', 'HIT'), ('DRAW KNIFE', 'KNIFE', 'DRAW'),
                ('USE KNIFE', 'HAMMER', 'CHOP'), ('USE PENCIL', 'BRUSH', 'DRAW'), ('HIT HAMMER', 'KNIFE', 'HIT')]
# Where the offline rollout's two distances differ by less than this share, which cue the
# movement follows is a toss-up for millimetres of live tracking: not asserted there.
CLEAR_MARGIN = 0.25
# A trained command whose offline rollout is this close to a second action.
TIE_MARGIN = 0.05


def follows(dtw, seen_action, word_action):
    return 'seen object' if dtw[seen_action] < dtw[word_action] else 'words'


def margin(dtw, seen_action, word_action):
    a, b = dtw[seen_action], dtw[word_action]
    return abs(a - b) / min(a, b)


def profile(dtw):
    """A movement's DTW distances to the 12 trained actions, in one order."""
    return np.array([dtw[name] for name in sorted(dtw)])


@pytest.fixture(scope='module')
def offline_profiles():
    """The offline closed-loop rollout of every incompatible condition (the evaluation's)."""
    return {(text, seen): offline_summary(default_checkpoint(), text, seen)['dtw'] for text, seen, _ in INCOMPATIBLE}


@pytest.mark.parametrize('text, seen, word_action', INCOMPATIBLE,
                         ids=['noun-abstract', 'noun-basic', 'verb', 'noun-abstract-2', 'noun-abstract-3', 'clean'])
def test_incompatible_condition_live_matches_the_evaluation(live, offline_profiles, text, seen, word_action):
    """The paper's question: with words and the seen tool in conflict, what does the movement
    do? Live, per trial, it must be the movement the evaluation's closed-loop rollout of the
    same network gives for these inputs: its DTW distances to the 12 actions nearer that
    rollout's than any other condition's (which a network that ignored the words or the seen
    tool would miss). Which cue it follows (nearer the seen tool's action or the words') is
    asserted where the rollout's answer is clear (CLEAR_MARGIN); conflicting inputs give blends
    whose nearest action flips with millimetres of tracking."""
    seen_action = LEXICON.action_for_tool(seen).name
    offline = offline_profiles[(text, seen)]
    live.place(seen, FEATURES[seen])
    done = expect_done(live.say(text))
    distance = {key: float(np.linalg.norm(profile(done['dtw']) - profile(dtw)))
                for key, dtw in offline_profiles.items()}
    measured = (f'{text} seeing {seen}: live follows the {follows(done["dtw"], seen_action, word_action)}, '
                f'offline the {follows(offline, seen_action, word_action)} (offline margin '
                f'{margin(offline, seen_action, word_action):.0%}); live profile to each rollout: {distance}')
    assert min(distance, key=distance.get) == (text, seen), measured
    if margin(offline, seen_action, word_action) >= CLEAR_MARGIN:
        assert follows(done['dtw'], seen_action, word_action) == follows(offline, seen_action, word_action), measured


def test_the_control_path_runs_at_real_time_priority_unless_told_not_to(live, ros_env, tmp_path):
    """By default on one machine (LOCALHOST discovery, as the tests run) the bridge and the
    network run SCHED_FIFO 40 where the machine permits it (the live graph), every other node
    ordinary and the bridge's render worker too; with
    ICUB_ROS_REALTIME_PRIORITY=0 (in a namespace of their own, beside the live graph) the bridge
    and the network run ordinary and say so (icub_ros.realtime)."""
    permitted = realtime_permitted()
    control = {(os.SCHED_FIFO, SUGGESTED_PRIORITY)} if permitted else {(os.SCHED_OTHER, 0)}
    for process in live.processes:
        policies = set(thread_policies(process.pid).values())
        on_path = process.name in ('icub_bridge', 'grounding_net')
        assert policies == (control if on_path else {(os.SCHED_OTHER, 0)}), (process.name, policies)
        if on_path:
            said = (f'real-time priority {SUGGESTED_PRIORITY} (SCHED_FIFO)' if permitted
                    else f'normal priority: real-time priority {SUGGESTED_PRIORITY} not')
            assert said in process.log(), process.name
    bridge = next(p for p in live.processes if p.name == 'icub_bridge')
    workers = child_pids(bridge.pid)
    assert workers, 'the bridge has no render worker'
    for worker in workers:  # (Mesa's own threads there run SCHED_BATCH)
        policies = {policy for policy, _ in thread_policies(worker).values()}
        assert not policies & {os.SCHED_FIFO, os.SCHED_RR}, (worker, policies)
    env = {**ros_env, PRIORITY_VARIABLE: '0'}
    args = ['--ros-args', '--params-file', str(params_file()), '-r', '__ns:=/ordinary_probe']
    asked = [NodeProcess('icub_bridge', env, args, tmp_path),
             NodeProcess('grounding_net', env, [*args, '-p', f'checkpoint:={default_checkpoint()}'], tmp_path)]
    try:
        said = f'normal priority ({PRIORITY_VARIABLE}=0'
        assert wait_for(lambda: all(said in p.log() for p in asked), 60), [p.log() for p in asked]
        for process in asked:
            policies = set(thread_policies(process.pid).values())
            assert policies == {(os.SCHED_OTHER, 0)}, (process.name, policies)
    finally:
        for process in asked:
            process.stop()
