"""CommandRunner's rules without ROS: acceptance, stepping, finishing, and what it refuses."""
import numpy as np
import pytest

from grounding_lab.data import load_dataset
from grounding_net.live import LiveNetwork
from grounding_net.runner import ECHO_LIMIT, CommandRunner, Grasp, RunnerConfig, Setpoint, Status, Words, echo
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS
from livegraph import default_checkpoint
from rosgraph import ROOT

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


def test_a_command_runs_its_steps_and_finishes_with_the_nearest_action(runner):
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear_robot(runner, 0.0)
    effects = runner.on_command(0.1, 'use [with] knife')
    accepted = statuses(effects, 'accepted')[0]
    assert accepted.command == 'use [with] knife' and accepted.fields['words'] == 'USE KNIFE'
    assert Grasp('precision') in effects  # the KNIFE is small (paper Sect. 4.2.2)
    steps = [s.fields['step'] for s in statuses(effects, 'executing')]
    now = 0.1
    while runner.execution is not None:
        now += 0.3
        setpoint = runner.execution.setpoints[-1]
        hear_robot(runner, now, setpoint)  # the arm reached its last set-point
        effects = runner.on_tick(now)
        steps += [s.fields['step'] for s in statuses(effects, 'executing')]
    assert steps == list(range(1, 13))
    done = statuses(effects, 'done')[0]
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
    hear_robot(runner, 0.31, far)
    assert runner.on_tick(0.2) == []                       # before the period
    assert runner.on_tick(0.31) == [] and runner.execution.step == 1   # the arm is not there
    hear_robot(runner, 0.5, runner.execution.setpoints[-1])
    assert statuses(runner.on_tick(0.5), 'executing')[0].fields['step'] == 2   # reached: step
    hear_robot(runner, 1.6, far)
    assert runner.on_tick(1.4) == []
    assert statuses(runner.on_tick(1.5), 'executing')[0].fields['step'] == 3   # step_timeout (1 s)
