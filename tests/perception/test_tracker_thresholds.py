"""The head tracker's thresholds, each tried just inside and just outside its default (a
changed value or a flipped comparison fails here): deadband_px 4, move_duration 0.75 s,
max_step 0.6 rad, min_step 0.002 rad, lost_timeout 1 s."""
import pytest

from head_tracker.control import HeadTracker, TrackerParams, TrackState

CENTRE = (160.0, 120.0)
RAD_PER_PX = 0.001   # a linear eye: the goal is the neck plus the pixel error times this


def solve(neck, pixel, centre):
    return {'neck_yaw': neck.get('neck_yaw', 0.0) - (pixel[0] - centre[0]) * RAD_PER_PX,
            'neck_pitch': neck.get('neck_pitch', 0.0) + (pixel[1] - centre[1]) * RAD_PER_PX}


LIMITS = {'neck_yaw': (-0.87, 0.87), 'neck_pitch': (-0.7, 0.38)}
NECK = {'neck_yaw': 0.0, 'neck_pitch': 0.0}


@pytest.fixture
def tracker():
    return HeadTracker(solve, LIMITS, TrackerParams())


def test_the_defaults():
    p = TrackerParams()
    assert (p.centre, p.deadband_px, p.move_duration) == (CENTRE, 4.0, 0.75)
    assert (p.max_step, p.min_step, p.lost_timeout) == (0.6, 0.002, 1.0)


@pytest.mark.parametrize('off_px, moves', [(3.9, False), (4.0, False), (4.1, True)])
def test_it_holds_within_deadband_4_px(tracker, off_px, moves):
    decision = tracker.on_target(0.0, 0.0, CENTRE[0] + off_px, CENTRE[1], NECK)
    assert (decision.command is not None) is moves
    assert tracker.state is (TrackState.MOVING if moves else TrackState.CENTRED)


@pytest.mark.parametrize('later, looks', [(0.74, False), (0.76, True)])
def test_a_shift_is_waited_for_move_duration_0_75_s(tracker, later, looks):
    assert tracker.on_target(0.0, 0.0, 260.0, 120.0, NECK).command is not None
    decision = tracker.on_target(later, later, 260.0, 120.0, NECK)
    assert (decision.command is not None) is looks


@pytest.mark.parametrize('frame_at, looks', [(0.74, False), (0.76, True)])
def test_a_frame_taken_before_the_shift_ended_is_ignored(tracker, frame_at, looks):
    tracker.on_target(0.0, 0.0, 260.0, 120.0, NECK)
    decision = tracker.on_target(2.0, frame_at, 260.0, 120.0, NECK)   # heard late, taken then
    assert (decision.command is not None) is looks


@pytest.mark.parametrize('error_rad, moved', [(0.59, 0.59), (0.61, 0.6), (-0.8, -0.6)])
def test_a_shift_covers_at_most_max_step_0_6_rad(tracker, error_rad, moved):
    decision = tracker.on_target(0.0, 0.0, CENTRE[0] - error_rad / RAD_PER_PX, CENTRE[1], NECK)
    assert decision.command['neck_yaw'] == pytest.approx(moved)


def test_a_shift_stays_inside_the_joint_limits(tracker):
    neck = {'neck_yaw': 0.8, 'neck_pitch': 0.0}
    decision = tracker.on_target(0.0, 0.0, CENTRE[0] - 300.0, CENTRE[1], neck)   # 0.3 rad more
    assert decision.command['neck_yaw'] == pytest.approx(0.87)


@pytest.mark.parametrize('step_rad, moves', [(0.0019, False), (0.0021, True)])
def test_corrections_under_min_step_0_002_rad_are_not_made(step_rad, moves):
    # 2 px off centre would be in the deadband: a tracker with no deadband isolates min_step
    tracker = HeadTracker(solve, LIMITS, TrackerParams(deadband_px=0.0))
    decision = tracker.on_target(0.0, 0.0, CENTRE[0] - step_rad / RAD_PER_PX, CENTRE[1], NECK)
    assert (decision.command is not None) is moves


@pytest.mark.parametrize('silent, lost', [(0.99, False), (1.01, True)])
def test_lost_after_lost_timeout_1_s(tracker, silent, lost):
    tracker.on_target(0.0, 0.0, CENTRE[0] + 1.0, CENTRE[1], NECK)    # centred
    decision = tracker.tick(silent)
    assert (tracker.state is TrackState.LOST) is lost
    assert decision.command is None


def test_never_lost_while_a_shift_is_under_way():
    tracker = HeadTracker(solve, LIMITS, TrackerParams(move_duration=2.0))
    tracker.on_target(0.0, 0.0, 260.0, 120.0, NECK)
    tracker.tick(1.5)
    assert tracker.state is TrackState.MOVING
    tracker.tick(2.01)
    assert tracker.state is TrackState.LOST
