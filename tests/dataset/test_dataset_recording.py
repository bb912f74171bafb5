"""The recorded actions: cycles, distinctness, and that they come from the arm's encoders."""
import itertools

import numpy as np
import pytest

from icub_sim.primitives import PathTiming, primitive_for

REACHED_M = 0.01


def excursions(distance_from_home) -> int:
    """How many times a path leaves home: rises above half its largest distance."""
    distance = np.asarray(distance_from_home)
    above = distance > 0.5 * distance.max()
    return int(above[0]) + int(np.sum(above[1:] & ~above[:-1]))


def test_iterative_actions_show_three_cycles_and_the_others_one(dataset):
    home = np.array(dataset['lexicon']['home'])
    for seq in dataset['sequences']:
        hand = np.linalg.norm(np.array(seq['hand_positions']) - home, axis=1)
        joints = np.array(seq['joints_rad'])
        joint_excursion = np.linalg.norm(joints - joints[0], axis=1)
        expected = 3 if seq['iterative'] else 1
        assert excursions(hand) == expected, seq['action']
        assert excursions(joint_excursion) == expected, seq['action']


def test_the_dense_encoder_trace_shows_the_same_cycles(recorded):
    home = np.array(recorded.lexicon.home)
    for action in recorded.actions:
        hand = np.linalg.norm(action.recording.trace_hand - home, axis=1)
        expected = 3 if recorded.lexicon.action(action.name).iterative else 1
        assert excursions(hand) == expected, action.name


def test_every_action_moves_the_arm_differently(recorded):
    for a, b in itertools.combinations(recorded.actions, 2):
        difference = np.abs(a.recording.joints_rad - b.recording.joints_rad).max()
        assert difference > 0.05, f'{a.name} and {b.name} differ by only {difference:.3f} rad'


def test_the_hand_reaches_each_target_and_comes_home(recorded):
    home = np.array(recorded.lexicon.home)
    for action in recorded.actions:
        hand = action.recording.hand_positions
        steps = len(hand) - 1
        repetitions = 3 if recorded.lexicon.action(action.name).iterative else 1
        at_target = [steps * (2 * k + 1) // (2 * repetitions) for k in range(repetitions)]
        for row in at_target:
            assert np.linalg.norm(hand[row] - np.array(action.target)) < REACHED_M, (action.name, row)
        for row in (0, steps):
            assert np.linalg.norm(hand[row] - home) < REACHED_M, (action.name, row)


def test_joints_are_the_encoders_not_the_plan(recorded):
    """The arm lags its commands and sags under gravity: encoder rows are not IK rows."""
    for action in recorded.actions:
        rec = action.recording
        assert 1e-4 < rec.max_tracking_error_rad < 0.5, action.name
        assert not np.allclose(rec.joints_rad[0], recorded.home_joints_rad, atol=1e-7), action.name
        assert np.allclose(rec.joints_rad[0], recorded.home_joints_rad, atol=0.02), action.name


def test_rows_are_sampled_at_k_T_over_12(recorded):
    timing = PathTiming()
    for action in recorded.actions:
        rec = action.recording
        repetitions = primitive_for(recorded.lexicon.action(action.name), recorded.lexicon).repetitions
        assert rec.duration_s == pytest.approx(repetitions * timing.cycle_s)
        np.testing.assert_allclose(rec.sample_times_s, np.arange(13) * rec.duration_s / 12)
        assert rec.joints_rad.shape == (13, 7)


def test_path_timing_must_split_into_control_periods():
    with pytest.raises(ValueError, match='whole control periods'):
        PathTiming(cycle_steps=361, control_steps=2)
