"""BridgeCore, the bridge without its node: real-time stepping, commands, camera service."""
import json
import math

import numpy as np
import pytest

from icub_bridge.commands import RobotCommandError
from icub_bridge.simulation import HOME_ARM_POSITIONS, MAX_LAG_S, BridgeConfig, BridgeCore, Pacer, home_arm_positions
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS
from icub_sim.world import TIME_STEP


@pytest.fixture(scope='module')
def core():
    bridge = BridgeCore.create(BridgeConfig())
    yield bridge
    bridge.close()


@pytest.mark.parametrize('source', ['built-in', 'dataset'])
def test_home_poses_put_the_hand_at_the_lexicon_home(core, source, tmp_path):
    home = HOME_ARM_POSITIONS if source == 'built-in' else home_arm_positions()[0]
    robot = core.world.robot
    saved = robot.positions(ARM_JOINTS)
    try:
        robot.reset(dict(zip(ARM_JOINTS, home)))
        position, _ = robot.hand_pose()
        np.testing.assert_allclose(position, core.world.lexicon.home, atol=1e-3)
    finally:
        robot.reset(dict(zip(ARM_JOINTS, saved)))


def test_the_core_starts_at_the_configured_pose():
    start = (-0.5, 0.6, 0.5, 1.1, -0.5, -0.2, 0.1)
    bridge = BridgeCore.create(BridgeConfig(start_arm=start, start_neck=(0.1, 0.0, -0.2)))
    try:
        np.testing.assert_allclose(bridge.world.robot.positions(ARM_JOINTS), start, atol=1e-9)
        np.testing.assert_allclose(bridge.world.robot.positions(NECK_JOINTS), (0.1, 0.0, -0.2), atol=1e-9)
    finally:
        bridge.close()


def test_home_comes_from_the_dataset_or_falls_back(tmp_path):
    dataset = tmp_path / 'd.json'
    dataset.write_text(json.dumps({'recording': {'home_joints_rad': [0.1] * 7}}))
    assert home_arm_positions(dataset) == ((0.1,) * 7, f'home_joints_rad of {dataset}')
    for text in ('{}', 'not json', json.dumps({'recording': {'home_joints_rad': [0.1] * 6}}),
                 json.dumps({'recording': {'home_joints_rad': ['x'] * 7}})):
        dataset.write_text(text)
        home, source = home_arm_positions(dataset)
        assert home == HOME_ARM_POSITIONS and 'built-in' in source and str(dataset) in source
    assert home_arm_positions(tmp_path / 'missing.json')[0] == HOME_ARM_POSITIONS


def test_advance_keeps_simulated_time_with_the_wall_clock(core):
    start = 1000.0
    core.advance(start)
    t0 = core.world.time
    for k in range(1, 51):
        core.advance(start + 0.01 * k)
    assert core.world.time - t0 == pytest.approx(0.5, abs=TIME_STEP)


def test_a_long_stall_is_dropped_not_replayed(core):
    core.advance(2000.0)
    t0, dropped = core.world.time, core.dropped_lag_s
    steps = core.advance(2010.0)
    assert steps == int(MAX_LAG_S / TIME_STEP)
    assert core.dropped_lag_s - dropped == pytest.approx(10.0 - MAX_LAG_S, abs=0.1)
    assert core.world.time - t0 == pytest.approx(MAX_LAG_S, abs=TIME_STEP)


def test_bad_commands_leave_the_set_points_alone(core):
    robot = core.world.robot
    goals = robot.goals(ARM_JOINTS + NECK_JOINTS).copy()
    for names, positions in ((['r_elbow', 'neck_yaw'], [1.0, 0.1]), (['r_elbow'], [math.nan]),
                             (['r_elbow'], [1.0, 2.0]), ([], [])):
        with pytest.raises(RobotCommandError):
            core.command_arm(names, positions)
    with pytest.raises(RobotCommandError):
        core.command_neck(['r_elbow'], [1.0])
    np.testing.assert_array_equal(robot.goals(ARM_JOINTS + NECK_JOINTS), goals)


def test_arm_commands_use_the_arm_duration(core):
    robot = core.world.robot
    core.command_arm(['r_elbow'], [1.3])
    k = robot.joint_names.index('r_elbow')
    assert robot._duration[k] == core.config.arm_duration
    core.command_neck(['neck_yaw'], [0.2])
    assert robot._duration[robot.joint_names.index('neck_yaw')] == core.config.neck_duration


def test_place_object_and_its_errors(core):
    core.place_object('KNIFE -0.3 0.05 0.2')
    assert core.world.tool_name == 'KNIFE'
    with pytest.raises(RobotCommandError, match='SPOON'):
        core.place_object('SPOON')
    with pytest.raises(ValueError, match='off the table'):
        core.place_object('SAW 3 3')
    assert core.world.tool_name == 'KNIFE'
    core.place_object('NONE')
    assert core.world.tool_name is None


def test_camera_service_returns_tagged_frames_at_its_pace(core):
    import time
    frames, start = [], time.monotonic()
    while time.monotonic() - start < 2.0:
        now = time.monotonic()
        frame = core.service_camera(now, tag=now)
        if frame is not None:
            frames.append((now, frame))
        time.sleep(0.005)
    assert len(frames) >= 10
    received, frame = frames[-1]
    assert frame.rgb.shape == (240, 320, 3)
    assert frame.tag < received  # the tag is the moment the frame was asked for


def test_bad_config_is_refused_before_anything_starts():
    with pytest.raises(ValueError, match='start_arm needs 7'):
        BridgeCore.create(BridgeConfig(start_arm=(0.0, 1.0)))
    with pytest.raises(ValueError, match='camera_period'):
        BridgeConfig(camera_period=-1.0).check()


def test_the_pacer_sends_each_tick_at_the_same_rate_however_the_ticks_jitter():
    due = Pacer(0.010, 0.010).due
    ticks = [0.0100 + 0.010 * k + jitter for k, jitter in enumerate([0.0, 0.003, 0.0001, 0.004, 0.0, 0.002] * 50)]
    assert all(due(t) for t in ticks)


def test_the_pacer_halves_a_tick_for_a_stream_at_half_its_rate():
    due = Pacer(0.020, 0.010).due
    sent = [due(0.010 * k + 0.0004 * (k % 3)) for k in range(1, 201)]
    assert sum(sent) == 100
    assert not any(a and b for a, b in zip(sent, sent[1:])), 'two in a row at half the rate'


def test_after_a_stall_the_pacer_sends_one_sample_not_a_burst():
    due = Pacer(0.010, 0.010).due
    assert due(1.000) and due(1.010)
    assert due(1.500)                        # a half-second stall: one sample now ...
    assert [due(1.500 + 0.010 * k) for k in range(1, 4)] == [True] * 3  # ... then the rate again
    assert not due(1.5301)                   # a second tick inside the same period sends nothing


@pytest.mark.parametrize('period, tick', [(0.01, 0.02), (0.0, 0.0), (float('nan'), 0.01), (0.01, -1.0)])
def test_a_pacer_needs_a_tick_no_slower_than_its_stream(period, tick):
    with pytest.raises(ValueError, match='tick_period <= period'):
        Pacer(period, tick)
