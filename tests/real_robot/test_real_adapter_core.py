"""icub_real_adapter's rules and the stand-in driver's, without a graph: the bridge's joint rule
before anything reaches the robot, the driver's joints and modes checked at start, the commands
as the driver will get them, and the switch that puts the adapter in the bridge's place."""
import math

import pytest
from fake_controlboard_nws import JOINTS, FakeBoard
from yarp_control_msgs.msg import Position, PositionDirect

from icub_graph.cli import UsageError
from icub_graph.launch import REAL_ADAPTER, GraphConfig
from icub_real_adapter.adapter import (
    COMMANDED,
    PUBLISHED,
    AdapterConfig,
    AdapterError,
    Commands,
    check_driver_joints,
    check_modes,
    check_reply,
)
from icub_ros.graph import NODES
from icub_sim.joint_commands import RobotCommandError, urdf_limits
from icub_sim.robot import ARM_JOINTS, DEFAULT_MODEL, NECK_JOINTS, TORSO_JOINTS

LIMITS = urdf_limits(DEFAULT_MODEL, COMMANDED)
ELBOW_LOW, ELBOW_HIGH = LIMITS['r_elbow']


def commands(mode='POSITION', offered=JOINTS, **kw):
    core = Commands(AdapterConfig(mode=mode, **kw), LIMITS, offered)
    names = [n for n in offered if n in PUBLISHED]
    core.joint_state(names, [0.5 if n == 'r_elbow' else 0.0 for n in names], [])
    return core


def test_the_urdf_limits_are_the_ones_pybullet_gives_the_bridge():
    from icub_sim.world import World
    world = World.create(physics=False)
    try:
        for name in COMMANDED:
            assert world.robot.limits(name) == pytest.approx(LIMITS[name]), name
    finally:
        world.close()


def test_a_driver_without_a_needed_joint_stops_the_start_naming_it():
    offered = [n for n in JOINTS if n not in ('r_elbow', 'neck_yaw')]
    with pytest.raises(AdapterError, match=r"no joint\(s\) r_elbow, neck_yaw .*remapper"):
        check_driver_joints(offered)
    check_driver_joints(list(reversed(JOINTS)))   # any order: names, never positions


def test_the_mode_is_confirmed_joint_by_joint():
    check_modes(['r_elbow', 'neck_yaw'], ['POSITION', 'POSITION'], 'POSITION')
    with pytest.raises(AdapterError, match='neck_yaw=IDLE'):
        check_modes(['r_elbow', 'neck_yaw'], ['POSITION', 'IDLE'], 'POSITION')
    with pytest.raises(AdapterError, match="set_modes answered 'NAMES_ERROR' \\(bad name\\)"):
        check_reply('set_modes', 'NAMES_ERROR', 'bad name')
    with pytest.raises(AdapterError, match='POSITION or POSITION_DIRECT'):
        AdapterConfig(mode='TORQUE').check()


@pytest.mark.parametrize('names, positions, why', [
    (['r_elbow'], [math.nan], 'non-finite'),
    (['r_elbow'], [math.inf], 'non-finite'),
    (['r_elbow', 'r_pinky'], [0.5, 0.1], "unknown joint\\(s\\) 'r_pinky'"),
    (['neck_yaw'], [0.1], "unknown joint\\(s\\) 'neck_yaw'"),     # a head joint on the arm's topic
    (['r_elbow', 'r_wrist_yaw'], [0.5], '2 names but 1 positions'),
    (['r_elbow', 'r_elbow'], [0.5, 0.6], 'more than once'),
    ([], [], 'empty'),
])
def test_a_bad_command_is_refused_before_the_driver_sees_it(names, positions, why):
    with pytest.raises(RobotCommandError, match=why):
        commands().command('right arm', names, positions)


def test_a_position_command_carries_known_names_clamped_targets_and_speeds_for_move_time():
    sent = commands(move_time=0.25, max_speed=10.0).command('right arm', ['r_elbow', 'r_shoulder_pitch'], [9.0, -0.1])
    assert not sent.direct and sent.names == ('r_elbow', 'r_shoulder_pitch')
    assert sent.positions == (ELBOW_HIGH, -0.1)
    assert sent.ref_velocities == pytest.approx(((ELBOW_HIGH - 0.5) / 0.25, 0.1 / 0.25))
    assert 'clamped' in sent.warnings[0]
    slow = commands(move_time=0.25, max_speed=0.3).command('right arm', ['r_elbow'], [ELBOW_LOW])
    assert slow.ref_velocities == (0.3,)
    still = commands().command('head', ['neck_yaw'], [0.0])
    assert still.ref_velocities == (AdapterConfig().min_speed,)   # no zero speed: the driver keeps the old one


def test_position_direct_is_opt_in_and_steps_at_most_max_step_from_the_measured_joint():
    sent = commands('POSITION_DIRECT', max_step=0.05).command('right arm', ['r_elbow'], [1.5])
    assert sent.direct and sent.positions == (pytest.approx(0.55),) and sent.ref_velocities == ()
    assert 'limited' in sent.warnings[0]
    near = commands('POSITION_DIRECT', max_step=0.05).command('right arm', ['r_elbow'], [0.52])
    assert near.positions == (0.52,) and not near.warnings


def test_no_command_before_the_driver_has_said_where_the_joints_are():
    core = Commands(AdapterConfig(), LIMITS, JOINTS)
    with pytest.raises(RobotCommandError, match='before the driver reported r_elbow'):
        core.command('right arm', ['r_elbow'], [0.5])


def test_joint_states_come_out_in_the_graphs_order_and_the_torso_is_assumed_only_when_absent():
    core = commands()
    names, positions, velocities = core.joint_state(list(JOINTS), [float(i) for i in range(len(JOINTS))], [])
    assert names == ARM_JOINTS + NECK_JOINTS + TORSO_JOINTS
    assert positions[names.index('neck_pitch')] == JOINTS.index('neck_pitch')
    assert velocities == (0.0,) * len(names) and not core.torso_assumed
    armless = Commands(AdapterConfig(torso=(0.1, 0.0, 0.0)), LIMITS, NECK_JOINTS + ARM_JOINTS)
    names, positions, _ = armless.joint_state(list(NECK_JOINTS + ARM_JOINTS), [0.0] * 10, [])
    assert armless.torso_assumed and positions[names.index('torso_pitch')] == 0.1
    assert core.joint_state(['r_elbow'], [0.1], []) is None            # a partial state is not the robot's
    assert core.joint_state(list(JOINTS), [0.0], []) is None            # nor one with lengths that differ


def test_the_stand_in_keeps_the_drivers_rules():
    board = FakeBoard(JOINTS)
    # a message with one unknown name is dropped whole, silently; so is one whose lengths differ
    assert board.position(Position(names=['r_elbow', 'r_pinky'], positions=[0.5, 0.1])) is None
    assert board.position(Position(names=['r_elbow'], positions=[0.5, 0.6])) is None
    assert board.position(Position(names=['r_elbow'], positions=[0.5])) == {'r_elbow': 0.5}
    # position-direct does nothing until set_modes; nothing checks NaN
    assert board.position_direct(PositionDirect(names=['r_elbow'], positions=[0.7])) == {}
    assert board.set_modes(['r_elbow'], ['POSITION_DIRECT']) == 'OK'
    assert board.position_direct(PositionDirect(names=['r_elbow'], positions=[math.nan]))['r_elbow'] != 0.0
    assert board.position(Position(names=['r_elbow'], positions=[0.5])) == {}   # no longer in POSITION
    assert board.set_modes(['r_pinky'], ['POSITION']) == 'NAMES_ERROR'
    assert board.set_modes(['r_elbow'], ['FLYING']) == 'INVALID'


def test_robot_real_puts_the_adapter_in_the_bridges_place_with_its_file():
    real = GraphConfig(robot='real')
    assert real.nodes() == (REAL_ADAPTER,) + NODES[1:] and GraphConfig().nodes() == NODES
    assert [p.name for p in real.params_files()] == ['graph.yaml', 'real_icub.yaml']
    move = [a for a in real.arguments(REAL_ADAPTER) if a.startswith('move_time:=')]
    assert move and float(move[0].split(':=')[1]) == pytest.approx(real.step_period_in_force() * 2 / 3, abs=1e-3)
    with pytest.raises(UsageError, match='--robot must be sim or real'):
        GraphConfig(robot='icub').check()
    with pytest.raises(UsageError, match='a real robot has none'):
        GraphConfig(robot='real', sim_time=True).check()


@pytest.mark.parametrize('args, expected', [('', 'LOCALHOST'), ('--robot real', 'unset'), ('--robot=real', 'unset'),
                                            ('--robot sim', 'LOCALHOST')])
def test_run_graph_leaves_discovery_to_the_user_for_a_real_robot(args, expected):
    """What scripts/run_graph.sh's environment (scripts/env.sh, which sees its arguments) sets."""
    import os
    import subprocess

    from rosgraph import ROOT
    env = {k: v for k, v in os.environ.items() if k not in ('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                             'FASTRTPS_DEFAULT_PROFILES_FILE')}
    script = f'source scripts/env.sh {args}; echo "${{ROS_AUTOMATIC_DISCOVERY_RANGE-unset}}"'
    result = subprocess.run(['bash', '-c', script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=30)
    assert result.stdout.strip() == expected, result
    chosen = subprocess.run(['bash', '-c', script], cwd=ROOT, env=dict(env, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET'),
                            capture_output=True, text=True, timeout=30)
    assert chosen.stdout.strip() == 'SUBNET'   # a user's choice stands either way
