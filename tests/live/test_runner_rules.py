"""CommandRunner's status transitions and thresholds, each at its edge.

Every command gets exactly one final answer (done, rejected or aborted), also one sent in the
window after the first command's last step and before its `done`. Every threshold of
RunnerConfig's defaults is tried just inside and just outside, so a changed value or a flipped
comparison fails here, not only as a symptom in a graph test.
"""
import numpy as np
import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT

from grounding_lab.data import load_dataset
from grounding_net.live import LiveNetwork
from grounding_net.runner import STALL_S, CommandRunner, Grasp, RunnerConfig, Setpoint, Status
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS

DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
NAMES = list(ARM_JOINTS) + list(NECK_JOINTS)
KNIFE, SAW = DATASET['features']['KNIFE'], DATASET['features']['SAW']
FINAL = ('done', 'rejected', 'aborted')


@pytest.fixture(scope='module')
def live():
    return LiveNetwork.from_files(default_checkpoint(), DATASET)


@pytest.fixture
def runner(live):
    return CommandRunner(live, ARM_JOINTS, RunnerConfig())


def hear(runner, now, arm=None):
    arm = runner.live.home if arm is None else arm
    return runner.on_joint_state(now, NAMES, [*arm, 0.0, 0.0, 0.0], stamp_ns=int(round(now * 1e9)))


def states(effects, state=None):
    return [e for e in effects if isinstance(e, Status) and (state is None or e.state == state)]


def start(runner, now=0.0, text='CHOP KNIFE', features=KNIFE):
    runner.on_features(now, features)
    hear(runner, now)
    effects = runner.on_command(now, text)
    assert states(effects, 'accepted'), effects
    return effects


def step_to_the_last(runner, now=0.0):
    """Reach every set-point a period apart until the last step went out; returns the time."""
    for _ in range(runner.execution.steps - 1):
        now = round(now + 0.31, 6)
        runner.on_features(now, KNIFE)
        hear(runner, now, runner.execution.setpoints[-1])
    assert runner.execution is not None and runner.execution.finished_stepping
    return now


# --- the window between the last step and `done` --------------------------------------------

def test_a_command_after_the_last_step_but_before_done_is_refused_and_the_first_gets_done(runner):
    start(runner)
    now = step_to_the_last(runner)
    # joint states keep coming (100 Hz): the finish waits for step_period and the arm, as a step does
    for t in (0.01, 0.1, 0.2, 0.29):
        assert hear(runner, now + t, runner.execution.setpoints[-1]) == []
    assert hear(runner, now + 0.35, runner.live.home) == []  # period over, the arm not at its set-point
    effects = runner.on_command(now + 0.36, 'CUT SAW')
    assert [s.state for s in states(effects)] == ['rejected'] and 'busy' in effects[0].fields['reason']
    assert not [e for e in effects if isinstance(e, (Setpoint, Grasp))]
    assert runner.execution is not None and runner.execution.command.text == 'CHOP KNIFE'
    finish = hear(runner, now + 0.4, runner.execution.setpoints[-1])
    done = states(finish, 'done')
    assert len(done) == 1 and done[0].command == 'CHOP KNIFE' and runner.execution is None
    runner.on_features(now + 0.45, SAW)
    assert states(runner.on_command(now + 0.45, 'CUT SAW'), 'accepted')   # idle again: accepted


def test_a_robot_lost_after_the_last_step_ends_the_command_aborted_never_done(runner):
    start(runner)
    now = step_to_the_last(runner)
    effects, t = [], now
    while t < now + 1.5:                        # ticks every 20 ms, no joint state
        t = round(t + 0.02, 6)
        effects += runner.on_tick(t)
    assert [s.state for s in states(effects)] == ['aborted'] and runner.execution is None
    assert not states(effects + hear(runner, t + 0.02), 'done')


def test_every_command_gets_exactly_one_final_answer(runner):
    """Commands every 0.13 s while a command runs, across its steps, its last step and its
    finish: each is answered once, and the accepted ones end once."""
    runner.on_features(0.0, KNIFE)
    answers: dict[str, list[str]] = {}
    now, sent = 0.0, 0
    hear(runner, now)
    while now < 10.0 or runner.execution is not None:
        now = round(now + 0.01, 6)
        runner.on_features(now, KNIFE)
        target = runner.execution.setpoints[-1] if runner.execution else runner.live.home
        effects = hear(runner, now, target) + runner.on_tick(now)
        if now < 10.0 and round(now * 100) % 13 == 0:
            # each command's own text (commands are case-insensitive); every fifth does not parse
            text = ''.join(c.lower() if sent >> i & 1 else c for i, c in enumerate('CHOPKNIFE'))
            text = f'{text[:4]} {text[4:]}'
            effects += runner.on_command(now, text + (' FLY' if sent % 5 == 4 else ''))
            sent += 1
        for status in states(effects):
            if status.command:
                answers.setdefault(status.command, []).append(status.state)
    finals = [s for history in answers.values() for s in history if s in FINAL]
    accepted = sum(h.count('accepted') for h in answers.values())
    assert accepted >= 3, answers
    assert len(finals) == sent == sum(h.count('rejected') for h in answers.values()) + accepted
    assert sum(h.count('done') for h in answers.values()) == accepted


# --- thresholds of accepting a command -------------------------------------------------------

@pytest.mark.parametrize('age, accepted', [(1.99, True), (2.01, False)])
def test_features_count_for_feature_timeout_2_s(runner, age, accepted):
    runner.on_features(0.0, KNIFE)
    hear(runner, age)
    effects = runner.on_command(age, 'CHOP KNIFE')
    assert bool(states(effects, 'accepted')) is accepted
    if not accepted:
        assert 'no tool in view' in effects[0].fields['reason']


@pytest.mark.parametrize('age, accepted', [(0.99, True), (1.01, False)])
def test_joint_states_count_for_joint_timeout_1_s(runner, age, accepted):
    hear(runner, 0.0)
    runner.on_features(age, KNIFE)
    effects = runner.on_command(age, 'CHOP KNIFE')
    assert bool(states(effects, 'accepted')) is accepted
    if not accepted:
        assert 'no joint states' in effects[0].fields['reason']


@pytest.mark.parametrize('silent, aborted', [(0.98, False), (1.02, True)])
def test_a_command_is_aborted_once_the_robot_is_silent_past_joint_timeout(runner, silent, aborted):
    start(runner)
    effects, t = [], 0.0
    while t < silent - 1e-9:
        t = round(t + 0.02, 6)
        effects += runner.on_tick(t)
    assert bool(states(effects, 'aborted')) is aborted


@pytest.mark.parametrize('gap, aborted', [(STALL_S - 0.01, True), (STALL_S + 0.01, False)])
def test_a_tick_after_a_gap_over_stall_s_does_not_judge_the_robot(runner, gap, aborted):
    assert STALL_S == 0.2
    start(runner)
    runner.on_tick(1.2 - gap)                   # the robot was last heard at 0
    assert bool(states(runner.on_tick(1.2), 'aborted')) is aborted


# --- thresholds of stepping -------------------------------------------------------------------

@pytest.mark.parametrize('after, steps', [(0.29, False), (0.31, True)])
def test_a_step_waits_step_period_0_3_s(runner, after, steps):
    start(runner)
    effects = hear(runner, after, runner.execution.setpoints[-1])
    assert bool(states(effects, 'executing')) is steps


@pytest.mark.parametrize('off, steps', [(0.019, True), (0.021, False)])
def test_a_step_waits_for_the_arm_within_reach_tolerance_0_02_rad(runner, off, steps):
    start(runner)
    arm = np.array(runner.execution.setpoints[-1], dtype=float)
    arm[3] += off                               # one joint off by `off`
    assert bool(states(hear(runner, 0.5, arm), 'executing')) is steps


@pytest.mark.parametrize('after, steps', [(0.99, False), (1.01, True)])
def test_an_arm_that_never_arrives_is_stepped_after_step_timeout_1_s(runner, after, steps):
    start(runner)
    far = np.array(runner.execution.setpoints[-1], dtype=float) + 0.5
    assert bool(states(hear(runner, after, far), 'executing')) is steps


# --- thresholds of the scene (SceneWatch) ----------------------------------------------------

def placed(runner, at=1.0, before=KNIFE):
    runner.on_features(0.0, before)
    runner.on_scene_change(at)
    assert not runner.scene.settled


@pytest.mark.parametrize('count, settled', [(2, False), (3, True)])
def test_a_new_tool_needs_settle_count_3_alike(runner, count, settled):
    placed(runner)
    for k in range(count):                      # spread over more than settle_time
        runner.on_features(1.1 + 1.2 * k / max(count - 1, 1), SAW)
    assert runner.scene.settled is settled


@pytest.mark.parametrize('span, settled', [(0.98, False), (1.02, True)])
def test_a_new_tool_needs_settle_time_1_s_of_agreement(runner, span, settled):
    placed(runner)
    for k in range(5):
        runner.on_features(1.1 + span * k / 4, SAW)
    assert runner.scene.settled is settled


@pytest.mark.parametrize('since_change, settled', [(1.48, False), (1.52, True)])
def test_the_same_tool_again_counts_after_same_scene_settle_1_5_s(runner, since_change, settled):
    placed(runner, at=1.0, before=KNIFE)
    for k in range(6):                          # settle_count and settle_time met before the end
        runner.on_features(1.0 + 0.2 * k, KNIFE)
    assert not runner.scene.settled
    runner.on_features(1.0 + since_change, KNIFE)
    assert runner.scene.settled is settled


@pytest.mark.parametrize('frame_after_change, counted', [(0.29, False), (0.31, True)])
def test_frames_count_from_frame_margin_0_3_s_after_the_change(runner, frame_after_change, counted):
    placed(runner, at=1.0)
    runner.on_frame(1.0 + frame_after_change)
    runner.on_features(1.5, SAW)
    assert (runner.scene.from_before == 0) is counted and runner.scene.heard == 1


@pytest.mark.parametrize('waited, answer', [(9.99, None), (10.01, 'rejected')])
def test_a_waiting_command_is_refused_after_scene_timeout_10_s(runner, waited, answer):
    placed(runner, at=0.5)
    hear(runner, 0.5)
    assert runner.on_command(1.0, 'CUT SAW') == []
    effects = runner.on_tick(1.0 + waited)
    assert [s.state for s in states(effects)] == ([answer] if answer else [])
    assert (runner.pending is None) is bool(answer)


def test_a_waiting_command_is_served_once_the_scene_settles(runner):
    placed(runner, at=0.5)
    hear(runner, 0.5)
    assert runner.on_command(0.6, 'CUT SAW') == []
    now = 0.6
    for _ in range(20):
        now = round(now + 0.07, 6)
        runner.on_features(now, SAW)
        hear(runner, now)
        effects = runner.on_tick(now)
        if effects:
            break
    assert [s.state for s in states(effects)] == ['accepted', 'executing'] and runner.pending is None


# --- the answer budget -----------------------------------------------------------------------

def test_answer_burst_100_at_once_then_answer_rate_100_a_second(runner):
    first = [runner.on_command(5.0, 'FLY KITE') for _ in range(101)]
    assert [bool(states(e, 'rejected')) for e in first] == [True] * 100 + [False]
    assert [s.fields['dropped'] for s in states(first[-1], 'dropped')] == [1]   # the first drop is told at once
    assert not states(runner.on_command(5.005, 'FLY KITE'), 'rejected')   # half a token refilled
    assert runner.dropped == 1
    assert states(runner.on_command(5.0151, 'FLY KITE'), 'rejected')      # 1.51 tokens: one answer
    assert states(runner.on_command(5.0252, 'FLY KITE'), 'rejected')      # 0.51 + 1.01
    assert not states(runner.on_command(5.0252, 'FLY KITE'), 'rejected')  # 0.52 left
    assert not states(runner.on_tick(5.99), 'dropped')                    # dropped_report_period: 1 s
    report = states(runner.on_tick(6.01), 'dropped')
    assert [(s.fields['dropped'], s.fields['dropped_total']) for s in report] == [(2, 3)]


def test_the_defaults_are_those_the_graph_and_the_docs_state():
    config = RunnerConfig()
    assert (config.feature_timeout, config.joint_timeout, config.step_period) == (2.0, 1.0, 0.3)
    assert (config.reach_tolerance, config.step_timeout) == (0.02, 1.0)
    assert (config.settle_count, config.settle_time, config.same_scene_settle) == (3, 1.0, 1.5)
    assert (config.frame_margin, config.scene_timeout) == (0.3, 10.0)
    assert (config.answer_rate, config.answer_burst, config.dropped_report_period) == (100.0, 100, 1.0)
