"""Detector + tracker + simulated robot in simulated time: centres the tool, then holds still."""
import math

import pytest

from icub_tools.closed_loop import ClosedLoop


@pytest.mark.parametrize('pitch, yaw', [(20, 20), (-20, 0)])
def test_tracker_centres_the_tool_within_two_seconds_and_stays(neutral, kinematics, detector, pitch, yaw):
    neutral.place_tool('BRUSH', -0.29, 0.10, 0.8)
    trial = ClosedLoop(neutral, kinematics, detector).run(
        {'neck_pitch': math.radians(pitch), 'neck_yaw': math.radians(yaw)}, 2.5)
    assert trial.frames[0].error_px > 60  # it really started off centre
    settle = trial.settle_time(10.0)
    assert settle is not None and settle <= 2.0, [(f.stamp, f.error_px) for f in trial.frames]
    # After settling, no further shifts beyond a small correction: no oscillation.
    assert len([t for t, _ in trial.commands if t > settle]) <= 1
    assert all(f.error_px <= 10.0 for f in trial.frames if f.stamp >= settle)
