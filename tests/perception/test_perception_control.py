"""The head tracker's law, with a synthetic eye whose geometry is known exactly."""
import math

import numpy as np
import pytest

from head_tracker.control import HeadTracker, TargetError, TrackerParams, TrackState
from head_tracker.gaze import solve_gaze
from icub_sim.camera import CameraIntrinsics
from perception_geometry.table_geometry import EyePose, TablePlane

K = CameraIntrinsics().matrix()
TILT = math.radians(60)  # the synthetic eye looks 60 degrees down at neck zero


def synthetic_eye(neck: dict) -> EyePose:
    """An eye 0.4 m above the plane z=0 that turns about its own centre (yaw about z, then pitch)."""
    yaw, pitch = neck.get('neck_yaw', 0.0), neck.get('neck_pitch', 0.0)
    down = TILT + pitch
    forward = np.array([math.cos(down) * math.cos(yaw), math.cos(down) * math.sin(yaw), -math.sin(down)])
    up = np.array([math.sin(down) * math.cos(yaw), math.sin(down) * math.sin(yaw), math.cos(down)])
    return EyePose.from_gaze([0.0, 0.0, 0.4], forward, up)


PLANE = TablePlane(K, 0.0)


def solve(neck, pixel, centre):
    return solve_gaze(synthetic_eye, PLANE, neck, pixel, centre)


def projected(neck, point):
    return PLANE.plane_to_pixels(synthetic_eye(neck), [point])[0]


@pytest.mark.parametrize('pixel', [(300, 30), (20, 220), (160, 200), (250, 120)])
def test_solved_gaze_brings_the_pixel_to_the_centre(pixel):
    start = {'neck_pitch': 0.05, 'neck_yaw': -0.1}
    point = PLANE.pixels_to_plane(synthetic_eye(start), [pixel])[0]
    goal = solve(start, pixel, (160, 120))
    assert np.allclose(projected(goal, point), (160, 120), atol=0.1)


def test_gaze_uses_the_intrinsics_not_a_gain():
    # A pixel 100 px right of centre on the optical axis row: the yaw needed is not 100/fx,
    # since the yaw axis is tilted against the optical axis, but the solver finds it.
    goal = solve({'neck_pitch': 0.0, 'neck_yaw': 0.0}, (260, 120), (160, 120))
    assert abs(goal['neck_yaw']) > 1.5 * math.atan(100 / K[0, 0])


def tracker(**params):
    limits = {'neck_pitch': (-0.7, 0.38), 'neck_yaw': (-0.87, 0.87)}
    return HeadTracker(solve, limits, TrackerParams(**params))


def test_holds_still_in_the_deadband():
    t = tracker(deadband_px=4.0)
    decision = t.on_target(1.0, 1.0, 162.0, 121.0, {'neck_pitch': 0.0, 'neck_yaw': 0.0})
    assert decision.command is None and t.state is TrackState.CENTRED


def test_one_shift_then_waits_for_it_to_end():
    t = tracker(move_duration=0.75)
    neck = {'neck_pitch': 0.0, 'neck_yaw': 0.0}
    first = t.on_target(1.0, 0.95, 250.0, 60.0, neck)
    assert first.command is not None and t.state is TrackState.MOVING
    assert t.on_target(1.5, 1.45, 250.0, 60.0, neck).command is None        # still moving
    assert t.on_target(1.9, 1.70, 250.0, 60.0, neck).command is None        # frame from mid-shift
    assert t.on_target(1.9, 1.80, 250.0, 60.0, neck).command is not None    # a fresh frame


def test_step_is_bounded_and_limits_respected():
    t = tracker(max_step=0.1)
    neck = {'neck_pitch': 0.0, 'neck_yaw': 0.8}
    goal = t.on_target(0.0, 0.0, 10.0, 230.0, neck).command
    assert abs(goal['neck_pitch']) <= 0.1 + 1e-12
    assert goal['neck_yaw'] <= 0.87 and abs(goal['neck_yaw'] - 0.8) <= 0.1 + 1e-12


def test_nan_target_is_refused():
    with pytest.raises(TargetError, match='not finite'):
        tracker().on_target(0.0, 0.0, float('nan'), 100.0, {})


def test_lost_after_timeout_and_never_moves_without_a_target():
    t = tracker(lost_timeout=1.0, move_duration=0.75)
    t.on_target(0.0, 0.0, 250.0, 60.0, {'neck_pitch': 0.0, 'neck_yaw': 0.0})
    assert t.tick(0.9).command is None and t.state is TrackState.MOVING
    decision = t.tick(1.2)
    assert decision.command is None and t.state is TrackState.LOST and 'lost' in decision.note


def test_repeated_shifts_converge_without_overshoot():
    # Iterate the law on the synthetic eye: each shift lands on the target; no sign flips.
    neck, point = {'neck_pitch': 0.3, 'neck_yaw': -0.35}, (0.35, 0.05)
    t, now, errors = tracker(deadband_px=1.0), 0.0, []
    for _ in range(4):
        u, v = projected(neck, point)
        errors.append(math.hypot(u - 160, v - 120))
        decision = t.on_target(now, now, u, v, neck)
        if decision.command:
            neck = {**neck, **decision.command}
        now += 1.0
    assert errors[0] > 50 and errors[1] < 1.0 and errors[-1] < 1.0
