"""Can the graph run faster than real time here? One JSON line of figures.

    .venv/bin/python tests/recording/bench_sim_time.py [--factors 1 2 4] [--command "USE KNIFE"]

For each real_time_factor the four nodes are started on use_sim_time (as tests/recording/
test_sim_time.py does), the tool is placed and the command said; measured: the physics rate
achieved against the wall clock while the command ran (sim seconds per wall second), the wall
seconds from placing the tool to `done`, whether the robot still did the command's action,
and the CPU seconds the four nodes (render workers included) spent per simulated second,
which bounds the rate on idle cores whatever else runs now: cores / that. A factor the
machine cannot keep up with shows as an achieved rate below it.
"""
import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent)]
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 200))


def cpu_seconds(pids) -> float:
    """User + system CPU seconds of these processes and their children (the render workers)."""
    ticks = os.sysconf('SC_CLK_TCK')
    by_parent, total = {}, 0.0
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                fields = open(f'/proc/{entry}/stat').read().rsplit(')', 1)[1].split()
            except OSError:
                continue
            by_parent.setdefault(int(fields[1]), []).append((int(entry), fields))
    stats = {pid: fields for children in by_parent.values() for pid, fields in children}
    stack = list(pids)
    while stack:
        pid = stack.pop()
        if pid in stats:
            total += (int(stats[pid][11]) + int(stats[pid][12])) / ticks
        stack.extend(child for child, _ in by_parent.get(pid, []))
    return total


def sim_now(graph) -> float:
    _, msg = graph.clock[-1]
    return msg.clock.sec + msg.clock.nanosec * 1e-9


def run_one(args, factor, env) -> dict:
    from livegraph import default_checkpoint
    from rosgraph import wait_for
    from test_sim_time import DATASET, SimTimeGraph
    with tempfile.TemporaryDirectory() as logs:
        graph = SimTimeGraph(env, default_checkpoint(), Path(logs), factor)
        try:
            graph.wait_until_up(120)
            if not wait_for(lambda: graph.clock, 30):
                raise AssertionError('no /clock from the bridge')
            pids = [p.pid for p in graph.processes]
            cpu_start, sim_start = cpu_seconds(pids), sim_now(graph)
            started = time.monotonic()
            # Settled by the wall clock: the detector's frames come at the renderer's pace.
            graph.place(args.tool, DATASET['features'][args.tool], timeout=60)
            said = time.monotonic()
            statuses = graph.say_and_wait(args.command, timeout=120)
            finished = time.monotonic()
            cpu_used, sim_used = cpu_seconds(pids) - cpu_start, sim_now(graph) - sim_start
            clock = [(t, m.clock.sec + m.clock.nanosec * 1e-9) for t, m in list(graph.clock) if said <= t <= finished]
        finally:
            graph.close()
    done = statuses[-1][1]
    achieved = (clock[-1][1] - clock[0][1]) / (clock[-1][0] - clock[0][0])
    # What the graph costs per simulated second, whatever the load: with the machine's cores
    # to itself, it could run at most cores / that many times real time.
    cpu_per_sim_s = cpu_used / sim_used
    return {'achieved_factor': round(achieved, 3), 'cpu_s_per_sim_s': round(cpu_per_sim_s, 3),
            'max_factor_on_idle_cores': round(os.cpu_count() / cpu_per_sim_s, 2),
            'place_to_done_wall_s': round(finished - started, 2),
            'command_wall_s': round(finished - said, 2), 'state': done['state'],
            'nearest_action': done.get('nearest_action'), 'right_action': done.get('nearest_action') == args.expected}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--factors', type=float, nargs='+', default=[1.0, 2.0, 4.0])
    parser.add_argument('--command', default='USE KNIFE')
    parser.add_argument('--tool', default='KNIFE')
    parser.add_argument('--expected', default='CHOP', help='the action the command should give')
    args = parser.parse_args()
    import rclpy
    rclpy.init()
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    results = {}
    load_at_start = os.getloadavg()[0]
    try:
        for factor in args.factors:
            print(f'bench_sim_time: factor {factor:g} ...', file=sys.stderr, flush=True)
            try:
                results[f'{factor:g}'] = run_one(args, factor, env)
            except AssertionError as err:  # the graph could not do it at this rate: a result too
                results[f'{factor:g}'] = {'failed': str(err).splitlines()[0]}
    finally:
        rclpy.try_shutdown()
    base = results.get('1')
    for figures in results.values():
        if base and 'command_wall_s' in base and 'command_wall_s' in figures:
            figures['speedup_vs_factor_1'] = round(base['command_wall_s'] / figures['command_wall_s'], 2)
    print(json.dumps({'bench': 'sim_time', 'command': args.command, 'cores': os.cpu_count(),
                      'load_average_1min': [round(load_at_start, 1), round(os.getloadavg()[0], 1)],
                      'factors': results}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
