"""CommandRunner's rules without ROS: acceptance, stepping, finishing, and what it refuses."""
import numpy as np
import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT

from grounding_lab.data import load_dataset
from grounding_net.live import LiveNetwork
from grounding_net.runner import ECHO_LIMIT, CommandRunner, Grasp, RunnerConfig, Setpoint, Status, Words, echo
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS

DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
NAMES = list(ARM_JOINTS) + list(NECK_JOINTS)


@pytest.fixture(scope='module')
def live():
    return LiveNetwork.from_files(default_checkpoint(), DATASET)


@pytest.fixture
def runner(live):
    return CommandRunner(live, ARM_JOINTS, RunnerConfig(feature_timeout=2.0, joint_timeout=1.0))


def hear_robot(runner, now, arm=None):
    arm = runner.live.home if arm is None else arm
    return runner.on_joint_state(now, NAMES, [*arm, 0.0, 0.0, 0.0], stamp_ns=int(now * 1e9))


def statuses(effects, state=None):
    return [e for e in effects if isinstance(e, Status) and (state is None or e.state == state)]


def test_the_first_joint_state_makes_it_ready_once(runner):
    assert statuses(hear_robot(runner, 0.0)) == [Status('ready', '')]
    assert hear_robot(runner, 0.01) == []


@pytest.mark.parametrize('prepare, reason', [
    (lambda r: None, 'no tool in view'),
    (lambda r: r.on_features(0.0, DATASET['features']['KNIFE']), 'no joint states'),
    (lambda r: (r.on_features(0.0, []), hear_robot(r, 0.0)), 'no tool in view'),
], ids=['nothing heard', 'no robot', 'empty features'])
def test_a_command_needs_a_tool_and_the_robot(runner, prepare, reason):
    prepare(runner)
    effects = runner.on_command(0.1, 'USE KNIFE')
    assert [s.state for s in statuses(effects)] == ['rejected']
    assert reason in effects[0].fields['reason']
    assert not [e for e in effects if isinstance(e, (Setpoint, Grasp))], 'a rejected command moved the arm'


def test_stale_inputs_are_not_used(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    assert 'no tool in view' in runner.on_command(2.5, 'USE KNIFE')[0].fields['reason']
    runner.on_features(2.5, DATASET['features']['KNIFE'])
    assert 'no joint states' in runner.on_command(2.6, 'USE KNIFE')[0].fields['reason']


def test_the_first_set_point_goes_out_before_anything_else(runner):
    # The arm waits for nothing: the grasp and the statuses each cost a publish (runner.py).
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    effects = runner.on_command(0.1, 'USE KNIFE')
    assert isinstance(effects[0], Setpoint), [type(e).__name__ for e in effects]
    assert Grasp('precision') in effects[1:] and statuses(effects, 'accepted')


def test_a_command_runs_its_steps_and_finishes_with_the_nearest_action(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    effects = runner.on_command(0.1, 'use [with] knife')
    accepted = statuses(effects, 'accepted')[0]
    assert accepted.command == 'use [with] knife' and accepted.fields['words'] == 'USE KNIFE'
    assert Grasp('precision') in effects  # the KNIFE is small (paper Sect. 4.2.2)
    steps = [s.fields['step'] for s in statuses(effects, 'executing')]
    now, heard = 0.1, {0: runner.live.home}  # stamp (ns) -> the arm joints heard with it
    for _ in range(100):  # 12 steps and the finish; bounded, so a broken rule fails, not hangs
        if runner.execution is None:
            break
        now += 0.3
        setpoint = runner.execution.setpoints[-1]
        effects = hear_robot(runner, now, setpoint)  # the arm reached its last set-point
        heard[int(now * 1e9)] = setpoint
        steps += [s.fields['step'] for s in statuses(effects, 'executing')]
    assert steps == list(range(1, 13))
    done = statuses(effects, 'done')[0]
    # Each executed row names the joint state it was read from, and holds that state's joints.
    stamps = done.fields['executed_stamps_ns']
    assert len(stamps) == 13 and stamps[0] == 0 and stamps == sorted(set(stamps))
    for stamp, row in zip(stamps, done.fields['executed_rad']):
        np.testing.assert_allclose(row, heard[stamp], atol=1e-5)
    assert done.fields['nearest_action'] == 'CHOP'
    assert Grasp('release') in effects and Words(done.fields['words_out']) in effects
    home = [e for e in effects if isinstance(e, Setpoint)][0]
    np.testing.assert_allclose(home.positions, runner.live.home)


def test_a_second_command_while_busy_is_rejected_and_changes_nothing(runner):
    runner.on_features(0.0, DATASET['features']['SAW'])
    hear_robot(runner, 0.0)
    runner.on_command(0.1, 'CUT SAW')
    before = runner.execution.step
    effects = runner.on_command(0.2, 'CHOP KNIFE')
    assert statuses(effects)[0].state == 'rejected' and 'busy' in effects[0].fields['reason']
    assert len(effects) == 1 and runner.execution.step == before


@pytest.mark.parametrize('names, positions, reason', [
    (['neck_pitch'], [0.0], 'no r_shoulder_pitch'),
    (NAMES, [0.0] * 3, 'names but'),
    (NAMES, [float('nan')] * len(NAMES), 'non-finite'),
])
def test_bad_joint_states_are_refused_and_not_kept(runner, names, positions, reason):
    hear_robot(runner, 0.0)
    kept = runner.joints
    with pytest.raises(ValueError, match=reason):
        runner.on_joint_state(0.1, names, positions, 0)
    assert runner.joints is kept


@pytest.mark.parametrize('values', [[1.0] * 15, [float('inf')] * 16])
def test_bad_features_are_refused_and_not_kept(runner, values):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    kept = runner.features
    with pytest.raises(ValueError, match='features of'):
        runner.on_features(0.1, values)
    assert runner.features is kept


def test_an_unknown_command_is_rejected_with_its_text_bounded(runner):
    text = 'FLY ' * 2000
    status = runner.on_command(0.0, text)[0]
    assert status.state == 'rejected'
    assert len(status.command) < ECHO_LIMIT + 40 and status.command == echo(text)
    assert str(len(text)) in status.command


@pytest.mark.parametrize('text', ['FLY ' * 2000, 'X' * 5000, ' '.join(f'W{i}' for i in range(3000))])
def test_the_reason_of_a_flood_of_words_is_bounded(runner, text):
    reason = runner.on_command(0.0, text)[0].fields['reason']
    assert reason.startswith('unknown word') and len(reason) < 400, reason


def test_a_step_waits_for_the_period_and_for_the_arm_but_not_forever(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_command(0.0, 'CHOP KNIFE')                  # step 1 at t = 0
    far = runner.live.home                                 # the arm has not moved yet
    assert hear_robot(runner, 0.2, runner.execution.setpoints[-1]) == []   # before the period
    assert hear_robot(runner, 0.31, far) == [] and runner.execution.step == 1   # the arm is not there
    assert runner.on_tick(0.4) == [] and runner.execution.step == 1    # a tick does not step
    reached = hear_robot(runner, 0.5, runner.execution.setpoints[-1])
    assert statuses(reached, 'executing')[0].fields['step'] == 2       # reached: step, on that state
    assert isinstance(reached[0], Setpoint)
    assert hear_robot(runner, 1.4, far) == []
    assert statuses(hear_robot(runner, 1.5, far), 'executing')[0].fields['step'] == 3   # step_timeout (1 s)


# --- faults end a command honestly ----------------------------------------------
def started(runner, tool='KNIFE', text='CHOP KNIFE', now=0.0):
    runner.on_features(now, DATASET['features'][tool])
    hear_robot(runner, now)
    effects = runner.on_command(now, text)
    assert statuses(effects, 'accepted'), effects
    return effects


def run_for(runner, start, seconds, hear=True, step=0.02):
    """Tick the runner for `seconds`, the arm reaching each set-point if `hear`; all effects."""
    effects, now = [], start
    while now < start + seconds:
        now = round(now + step, 6)
        if hear:
            target = runner.execution.setpoints[-1] if runner.execution else runner.live.home
            effects += hear_robot(runner, now, target)
        effects += runner.on_tick(now)
    return effects


def assert_aborted_without_motion(effects, reason):
    aborted = statuses(effects, 'aborted')
    assert len(aborted) == 1 and reason in aborted[0].fields['reason'], statuses(effects)
    after = effects[effects.index(aborted[0]):]
    assert not [e for e in after if isinstance(e, (Setpoint, Grasp))], 'a set-point went out after the abort'
    assert not statuses(effects, 'done'), 'an aborted command was reported done'


def test_joint_states_that_stop_abort_the_command_and_it_never_ends_done(runner):
    started(runner)
    effects = run_for(runner, 0.0, 1.0)          # three steps with the robot heard
    assert runner.execution is not None and runner.execution.step >= 3
    effects = run_for(runner, 1.0, 5.0, hear=False)
    assert_aborted_without_motion(effects, 'no joint states for')
    assert runner.execution is None
    runner.on_features(6.0, DATASET['features']['KNIFE'])
    assert 'no joint states' in runner.on_command(6.1, 'CHOP KNIFE')[0].fields['reason']
    assert statuses(hear_robot(runner, 6.2)) == [Status('ready', '')]   # heard again: ready
    runner.on_features(6.2, DATASET['features']['KNIFE'])
    assert statuses(runner.on_command(6.3, 'CHOP KNIFE'), 'accepted')


@pytest.mark.parametrize('restart', ['stamps go back', 'new publisher'])
def test_a_robot_that_restarts_aborts_the_command(runner, restart):
    started(runner)
    run_for(runner, 0.0, 0.6)                         # stamps 0.02 .. 0.6 s
    assert runner.execution is not None
    if restart == 'stamps go back':   # a restarted bridge's physics time starts at 0
        effects = runner.on_joint_state(0.7, NAMES, [*runner.live.home, 0, 0, 0], stamp_ns=10**6, sequence=None)
    else:                             # same clock, but its stream counts from 1 again
        runner.joint_sequence = 500
        effects = runner.on_joint_state(0.7, NAMES, [*runner.live.home, 0, 0, 0],
                                        stamp_ns=runner.joint_stamp_ns + 10**7, sequence=1)
    assert_aborted_without_motion(effects + run_for(runner, 0.7, 1.0), 'the robot restarted')
    assert Status('ready', '') in effects
    runner.on_features(1.8, DATASET['features']['KNIFE'])
    assert statuses(runner.on_command(1.8, 'CHOP KNIFE'), 'accepted')   # the next command runs


def test_a_non_finite_joint_state_aborts_the_command(runner):
    started(runner)
    run_for(runner, 0.0, 0.5)
    bad = [*runner.live.home, 0.0, float('nan'), 0.0]    # a NaN on the neck is a faulty robot too
    with pytest.raises(ValueError, match='non-finite') as refused:
        runner.on_joint_state(0.6, NAMES, bad, stamp_ns=int(0.6e9))
    assert_aborted_without_motion(refused.value.effects + run_for(runner, 0.6, 2.0), 'non-finite')


def test_a_bad_joint_state_without_a_command_aborts_nothing(runner):
    hear_robot(runner, 0.0)
    with pytest.raises(ValueError) as refused:
        runner.on_joint_state(0.1, NAMES, [float('inf')] * len(NAMES), 0)
    assert refused.value.effects == []


def test_sequence_numbers_that_count_on_are_no_restart(runner):
    started(runner)
    for k in range(1, 30):
        now = k * 0.02
        target = runner.execution.setpoints[-1]
        assert not statuses(runner.on_joint_state(now, NAMES, [*target, 0, 0, 0], int(now * 1e9), k), 'aborted')
        runner.on_tick(now)
    assert runner.execution is not None


# --- a flood gets one answer per command, or a count ---------------------------------------
def test_a_flood_is_answered_or_counted_exactly(runner):
    started(runner, now=0.0)
    answers, dropped, sent, now = 0, 0, 0, 0.0
    for k in range(5000):                        # 1000 commands a second for 5 s
        now = 0.001 * (k + 1)
        effects = runner.on_command(now, 'USE SAW' if k % 2 else 'X' * 5000)
        sent += 1
        answers += len([s for s in statuses(effects) if s.state == 'rejected'])
        dropped += sum(s.fields['dropped'] for s in statuses(effects, 'dropped'))
        if k % 20 == 0:
            for s in statuses(runner.on_tick(now), 'dropped'):
                dropped += s.fields['dropped']
    for s in statuses(runner.on_tick(now + 2.0), 'dropped'):
        dropped += s.fields['dropped']
    assert answers + dropped == sent and dropped == runner.dropped_total > 0
    assert answers <= runner.config.answer_burst + runner.config.answer_rate * 5 + 1
    assert runner.dropped == 0


def test_commands_at_a_normal_pace_are_all_answered(runner):
    for k in range(500):
        effects = runner.on_command(k * 0.02, 'FLY KNIFE')   # 50 a second: under the budget
        assert [s.state for s in statuses(effects)] == ['rejected']
    assert runner.dropped_total == 0


# --- features latched only when they belong to the scene -----------------------------------
def test_a_command_right_after_a_placement_waits_for_the_new_tool(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_scene_change(0.1)                                  # SAW placed
    assert runner.on_command(0.15, 'CUT SAW') == []              # waits: the features are the KNIFE's
    runner.on_features(0.2, DATASET['features']['KNIFE'])        # stale frames still say KNIFE
    hear_robot(runner, 0.2)
    assert runner.on_tick(0.2) == []
    runner.on_features(0.25, DATASET['features']['HAMMER'])      # a partly seen saw, read wrong
    for k in range(3):
        runner.on_features(0.3 + 0.07 * k, DATASET['features']['SAW'])
    assert runner.on_tick(0.5) == []                             # not stable for settle_time yet
    for k in range(14):                                          # 15 frames over 1.02 s
        runner.on_features(0.51 + 0.07 * k, DATASET['features']['SAW'])
    hear_robot(runner, 1.44)
    effects = runner.on_tick(1.45)
    accepted = statuses(effects, 'accepted')
    assert accepted and accepted[0].command == 'CUT SAW'
    np.testing.assert_array_equal(runner.execution.features, np.round(DATASET['features']['SAW']))


def test_the_same_tool_placed_again_counts_after_the_settle_time(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_scene_change(1.0)
    assert runner.on_command(1.0, 'CHOP KNIFE') == []
    now = 1.0
    while now < 2.4:
        now += 0.07
        runner.on_features(now, DATASET['features']['KNIFE'])
        hear_robot(runner, now)
        assert not statuses(runner.on_tick(now), 'accepted'), f'accepted at {now}: old frames could be stale'
    for _ in range(4):
        now += 0.07
        runner.on_features(now, DATASET['features']['KNIFE'])
        hear_robot(runner, now)
        effects = runner.on_tick(now)
        if statuses(effects, 'accepted'):
            break
    assert statuses(effects, 'accepted')


def test_a_tool_never_recognised_is_rejected_after_the_scene_timeout(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_scene_change(0.1)
    assert runner.on_command(0.2, 'CUT SAW') == []
    assert 'busy' in runner.on_command(0.3, 'USE PEN')[0].fields['reason']   # one waits at a time
    assert runner.on_tick(10.0) == []
    rejected = statuses(runner.on_tick(10.2), 'rejected')
    assert rejected and 'tool not yet recognised' in rejected[0].fields['reason']
    assert rejected[0].fields['scene'] == 'no features heard since the change'


def test_a_refusal_says_what_the_features_since_the_change_were(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_scene_change(1.0)
    runner.on_command(1.1, 'CUT SAW')
    for t in (1.2, 1.4, 1.6):  # from a frame taken before the change: not counted
        runner.on_frame(0.9)
        runner.on_features(t, DATASET['features']['SAW'])
    runner.on_frame(1.5)
    for t in (2.0, 2.2):  # two alike from after it, short of settle_count
        runner.on_features(t, DATASET['features']['SAW'])
    rejected = statuses(runner.on_tick(11.2), 'rejected')
    assert rejected[0].fields['scene'] == ('5 features heard since the change, 3 of them from frames taken before it '
                                           '(the last of those 0.40 s short of the change + frame_margin), the last 2 '
                                           'alike (settle_count 3)'), rejected


def test_a_bad_command_after_a_placement_is_rejected_at_once(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    runner.on_scene_change(0.1)
    assert statuses(runner.on_command(0.2, 'FLY KNIFE'), 'rejected')


def test_a_stalled_runner_does_not_mistake_its_own_stall_for_a_silent_robot(runner):
    started(runner)
    run_for(runner, 0.0, 0.5)
    step = runner.execution.step
    # This process slept 1.5 s: the tick runs before the joint states queued meanwhile.
    assert not statuses(runner.on_tick(2.0), 'aborted')
    hear_robot(runner, 2.0, runner.execution.setpoints[-1])
    effects = run_for(runner, 2.0, 0.5)
    assert not statuses(effects, 'aborted') and runner.execution.step > step


def test_a_lagging_detector_s_old_frames_never_settle_the_scene(runner):
    """Stale frames (stamped before the change) keep saying KNIFE for longer than the
    same-scene settle time: they do not count; the first frames after it do."""
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_scene_change(1.0)                                  # SAW placed at t = 1 s
    assert runner.on_command(1.0, 'CUT SAW') == []
    now = 1.0
    while now < 4.0:                                             # 3 s of the old frames
        now += 0.07
        runner.on_frame(now - 2.5)                               # taken 2.5 s ago
        runner.on_features(now, DATASET['features']['KNIFE'])
        hear_robot(runner, now)
        assert not statuses(runner.on_tick(now), 'accepted'), f'latched an old frame at {now:.2f}'
    while not statuses(effects := runner.on_tick(now), 'accepted') and now < 6.0:
        now += 0.07
        runner.on_frame(now - 0.1)                               # now frames after the change
        runner.on_features(now, DATASET['features']['SAW'])
        hear_robot(runner, now)
    assert statuses(effects, 'accepted') and runner.execution.command.text == 'CUT SAW'
    np.testing.assert_array_equal(runner.execution.features, np.round(DATASET['features']['SAW']))


def test_a_refusal_after_one_feature_says_one_feature(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    runner.on_scene_change(1.0)
    runner.on_command(1.1, 'CUT SAW')
    runner.on_frame(1.5)
    runner.on_features(2.0, DATASET['features']['SAW'])
    rejected = statuses(runner.on_tick(11.2), 'rejected')
    assert rejected[0].fields['scene'] == '1 feature heard since the change, the last 1 alike (settle_count 3)'
