"""Simulated time: the bridge publishes /clock from physics time, the nodes follow it with
use_sim_time, and the network's step period counts simulated seconds, so the graph does the
same thing when physics runs at half real time as at full speed."""
import json

import numpy as np
import pytest
from livegraph import LiveGraph, default_checkpoint
from rosgraph import ROOT, wait_for
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from grounding_lab import dtw
from grounding_lab.data import load_dataset
from icub_bridge.simulation import BridgeConfig, BridgeCore
from icub_sim.world import TIME_STEP

DATASET = load_dataset(ROOT / 'data' / 'dataset_v1.json')
COMMAND, TOOL = 'USE KNIFE', 'KNIFE'


def test_physics_runs_at_the_real_time_factor():
    core = BridgeCore.create(BridgeConfig(real_time_factor=0.5))
    try:
        core.advance(100.0)
        start = core.sim_time
        for k in range(1, 101):
            core.advance(100.0 + 0.01 * k)   # one wall second
        assert core.sim_time - start == pytest.approx(0.5, abs=TIME_STEP)
    finally:
        core.renderer.wait_ready()  # a worker closed while it loads complains on stderr
        core.close()
    with pytest.raises(ValueError, match='real_time_factor'):
        BridgeConfig(real_time_factor=0.0).check()


class SimTimeGraph(LiveGraph):
    """LiveGraph's four nodes, each with use_sim_time, the bridge at `factor` x real time."""

    def __init__(self, env, checkpoint, log_dir, factor: float):
        sim_time = ['-p', 'use_sim_time:=true']
        super().__init__(env, checkpoint, log_dir, extra_args={
            'icub_bridge': [*sim_time, '-p', f'real_time_factor:={factor}'],
            'object_detector': sim_time, 'head_tracker': sim_time,
            'grounding_net': [*sim_time, '-p', f'checkpoint:={checkpoint}']})
        self.clock = self.client.collect(Clock, '/clock', keep=100000)

    def say_and_wait(self, text: str, timeout: float = 60.0):
        """(receive time, status) of `text` heard after sending it, up to the final one.
        (Status stamps are sim time here, so the LiveGraph's wall-clock filter does not apply.)"""
        heard = len(self.statuses)
        self.say_pub.publish(String(data=text))

        def final():
            mine = [(t, json.loads(m.data)) for t, m in list(self.statuses)[heard:]]
            mine = [(t, s) for t, s in mine if s['command'] == text]
            return mine if mine and mine[-1][1]['state'] in ('done', 'rejected') else None
        result = wait_for(final, timeout)
        assert result, f'no final status for {text!r}:\n' + self.logs()
        return result


def run_command(ros_env, log_dir, factor):
    graph = SimTimeGraph(ros_env, default_checkpoint(), log_dir, factor)
    try:
        graph.wait_until_up(120)
        graph.place(TOOL, DATASET['features'][TOOL], timeout=40)
        statuses = graph.say_and_wait(COMMAND, timeout=60 / factor)
        clock = [(t, m.clock.sec + m.clock.nanosec * 1e-9) for t, m in list(graph.clock)]
        return statuses, clock
    finally:
        graph.close()


@pytest.mark.graph
def test_half_rate_physics_gives_the_same_actions(ros_env, ros_context, tmp_path):
    runs = {factor: run_command(ros_env, tmp_path / f'logs-{factor}', factor) for factor in (1.0, 0.5)}
    figures = {}
    for factor, (statuses, clock) in runs.items():
        done = statuses[-1][1]
        assert done['state'] == 'done', done
        # /clock advanced at the factor against the wall clock (over the run's last 5 s).
        recent = [(t, c) for t, c in clock if t > clock[-1][0] - 5.0]
        achieved = (recent[-1][1] - recent[0][1]) / (recent[-1][0] - recent[0][0])
        # Statuses are stamped in sim time (seconds since the bridge started, not the epoch).
        steps = [(t, s) for t, s in statuses if s['state'] == 'executing']
        assert len(steps) == 12 and done['stamp'] < 1e6
        figures[factor] = dict(achieved_factor=round(achieved, 3), nearest=done['nearest_action'],
                               words_out=done['words_out'],
                               sim_step_s=round(float(np.median(np.diff([s['stamp'] for _, s in steps]))), 3),
                               wall_step_s=round(float(np.median(np.diff([t for t, _ in steps]))), 3))
    print('\nsim time:', json.dumps(figures))
    full, half = runs[1.0][0][-1][1], runs[0.5][0][-1][1]
    # Physics really ran at about half speed in the second run (a loaded machine can slow the
    # first run below real time too: the lag is dropped, sim time stays consistent).
    assert figures[0.5]['achieved_factor'] <= 0.55 and figures[1.0]['achieved_factor'] >= 1.4 * figures[0.5][
        'achieved_factor'], figures
    for run in figures.values():
        # A step comes a step period (0.3 s) after the last, or a little later while the arm
        # is still reaching: in sim seconds, so on the wall clock it lasts sim / physics rate.
        assert 0.29 <= run['sim_step_s'] <= 0.45, figures
        assert run['wall_step_s'] * run['achieved_factor'] == pytest.approx(run['sim_step_s'], rel=0.25), figures
    assert figures[0.5]['sim_step_s'] == pytest.approx(figures[1.0]['sim_step_s'], abs=0.05), figures
    assert half['nearest_action'] == full['nearest_action']
    assert half['words_out'] == full['words_out']
    assert sorted(half['dtw'], key=half['dtw'].get)[:3] == sorted(full['dtw'], key=full['dtw'].get)[:3]
    # The same movement, up to transport jitter: the two executed trajectories are far closer
    # to each other than the nearest trained action is to the second nearest.
    between = dtw.distance(np.array(half['executed_rad']), np.array(full['executed_rad']))
    ranked = sorted(full['dtw'].values())
    print(f'DTW half-rate vs full-rate run {between:.4f}; full run to its nearest {ranked[0]:.4f}, '
          f'to the second nearest {ranked[1]:.4f}')
    assert between < 0.25 * ranked[1], (between, ranked[:2])
