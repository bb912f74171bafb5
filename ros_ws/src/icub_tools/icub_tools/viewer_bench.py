"""The viewer benchmark: what the viewer costs the graph, viewer on against off, in one run.

Against a running graph (scripts/bench_graph.sh --viewer starts one): alternates phases
without and with the viewer (its node, plus a page open in headless Chromium that draws
every frame), and in each phase measures the joint-state rate a subscriber receives and the
latency of commands (command -> first arm set-point; joint state -> set-point as
grounding_net reports it). Prints one JSON line: the figures of each condition and the
ratios on/off. The phases alternate (off, on, off, on, ...) so a change of the machine's
load during the run falls on both conditions.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from icub_graph.cli import Parser
from icub_graph.client import GraphClient, final_state
from icub_graph.model import default_model
from icub_ros import qos, topics, transport
from icub_ros.stamps import stamp_seconds
from icub_viewer.browser import headless_chromium

from .bench_stats import paired_ratio_interval, ratio_interval, verdict
from .stand_ins import KINDS, StandIn, make_idle, stop_process


class BenchClient(GraphClient):
    """The harness's client, and the stamps of the joint states and set-points it hears."""

    def __init__(self):
        super().__init__('icub_viewer_bench')
        self.joint_times: list[float] = []
        self.setpoint_times: list[float] = []
        # Both are timed by the stamps the graph gave them (the bridge's, the network's; wall
        # clock, the bench graph has no sim time), not by when this process heard them: this
        # process also drives the browser, and its own waits are not the graph's. The joint
        # states come reliable and deeply queued, so a busy moment here loses none of them.
        stamp = lambda store: (lambda msg: store.append(stamp_seconds(msg.header.stamp)))  # noqa: E731
        self.node.create_subscription(JointState, topics.JOINT_STATES, stamp(self.joint_times),
                                      qos.JOINT_STATE_COUNTER)
        self.node.create_subscription(JointState, topics.ARM_COMMAND, stamp(self.setpoint_times), qos.COMMAND)

    def command(self, text: str) -> dict | None:
        """Say `text`; (ms to the first set-point, its steps' loop latencies) once done."""
        sent = self.send(text)
        final = final_state(self.wait_final(text, sent, 30.0))
        if final is None or final['state'] != 'done':
            return None
        first = min((t for t in list(self.setpoint_times) if t >= sent), default=None)
        steps = [s for s in self.statuses_of(text, sent) if s['state'] == 'executing']
        # The network's own share of it (its callback -> the set-point out); the rest is the
        # way there: this process's publish, DDS, the network's executor waking.
        in_node = next((s['command_to_setpoint_ms'] for s in steps if 'command_to_setpoint_ms' in s), None)
        return {'first_setpoint_ms': (first - sent) * 1e3, 'in_node_ms': in_node,
                'loop_ms': [s['joint_state_to_setpoint_ms'] for s in steps]}


def record_joint_stamps(path: str) -> int:
    """The counter process (--stamps-to): a lean node of its own that writes the stamp of every
    joint state it hears to `path`, one per line, until SIGTERM. The rate of the graph is
    counted here, away from the process that drives the browser (playwright shares its GIL)."""
    import signal

    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = Node(f'icub_viewer_bench_counter_{os.getpid()}')
    with open(path, 'w', buffering=1) as out:
        node.create_subscription(JointState, 'icub/joint_states',
                                 lambda m: out.write(f'{stamp_seconds(m.header.stamp):.6f}\n'),
                                 qos.JOINT_STATE_COUNTER)
        executor = EventsExecutor()
        executor.add_node(node)
        while not stop:
            executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


class JointStampCounter:
    """The counter process, started and stopped (by its PID) by the benchmark."""

    def __init__(self, log_dir: Path):
        self.path = log_dir / f'joint-stamps-{os.getpid()}.txt'
        self.process = subprocess.Popen([sys.executable, '-m', 'icub_tools.viewer_bench',
                                         '--stamps-to', str(self.path)])

    def rate(self, start: float, end: float) -> float:
        stamps = {float(line) for line in self.path.read_text().split()}
        return sum(start <= t <= end for t in stamps) / (end - start)

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(10)


def cpu_seconds(pids) -> float:
    """User + system CPU time of these processes so far (their own, not their children's)."""
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
        except (OSError, IndexError, ValueError):
            pass
    return total


def machine_ticks() -> tuple[int, int]:
    """(stolen, all) CPU ticks of the whole machine so far, from /proc/stat. Stolen time is
    what the hypervisor gave to other guests: a phase that lost much of it measured a busy
    host, not the viewer."""
    fields = [int(v) for v in Path('/proc/stat').read_text().split('\n', 1)[0].split()[1:]]
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def graph_nodes(log_dir: Path) -> dict[str, int]:
    """The graph's node PIDs, from run_graph's log in `log_dir` (the last start of each)."""
    try:
        text = (log_dir / 'run_graph.log').read_text()
    except OSError:
        return {}
    return {name: int(pid) for name, pid in re.findall(r'run_graph: started (\w+) \(pid (\d+)', text)}


def renice(pids, niceness: int) -> None:
    """Set these processes' niceness (the browser's: each tab's renderer is a new process)."""
    for pid in pids:
        try:
            os.setpriority(os.PRIO_PROCESS, pid, niceness)
        except OSError:
            pass  # gone meanwhile


def processes_with(fragment: str) -> list[int]:
    """PIDs whose command line contains `fragment` (the browser's own profile directory)."""
    pids = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                if fragment in (entry / 'cmdline').read_bytes().decode(errors='replace'):
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


class Viewer:
    """The viewer node as a process (stopped by its PID) with one browser tab on its page."""

    def __init__(self, browser, log_dir: Path, idle_class: bool = False):
        self.log_path = log_dir / f'icub_viewer-bench-{os.getpid()}.log'
        self.log = open(self.log_path, 'w')
        script = Path(sys.executable).with_name('icub_viewer')  # the venv's, beside this Python
        self.process = subprocess.Popen([str(script) if script.exists() else 'icub_viewer',
                                         '--ros-args', '-p', 'port:=0'],
                                        stdout=self.log, stderr=subprocess.STDOUT)
        url = None
        for _ in range(300):
            found = re.search(r'viewer at (http://\S+/)', self.log_path.read_text())
            if found:
                url = found.group(1)
                break
            if self.process.poll() is not None:
                break
            time.sleep(0.1)
        if url is None:
            self.stop()
            raise RuntimeError(f'the viewer did not start: see {self.log_path}')
        self.page = browser.new_page()
        if idle_class:  # the node and the whole browser, the new tab's renderer included
            make_idle([self.process.pid] + processes_with(browser.profile_dir))
        self.page.goto(url)
        self.page.wait_for_function('window.viewerStats.cameraFrames > 5', timeout=30_000)

    def frames(self) -> int:
        return self.page.evaluate('window.viewerStats.cameraFrames')

    def stop(self):
        if getattr(self, 'page', None) is not None:
            self.page.close()
        stop_process(self.process)
        self.log.close()


def summary(values) -> dict:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {'n': 0}
    return {'median': round(float(np.median(values)), 3), 'p95': round(float(np.percentile(values, 95)), 3),
            'n': int(values.size)}


def measure_phase(client: BenchClient, text: str, repeats: int) -> dict:
    """Commands back to back; the joint-state rate over the same time. A command that is
    not done (grounding_net aborts one when joint states stop for a second) is counted."""
    start = time.time()
    first_ms, in_node_ms, loop_ms, not_done = [], [], [], 0
    for _ in range(repeats):
        result = client.command(text)
        if result is None:
            not_done += 1
            time.sleep(1.0)
            continue
        first_ms.append(result['first_setpoint_ms'])
        if result['in_node_ms'] is not None:
            in_node_ms.append(result['in_node_ms'])
        loop_ms += result['loop_ms']
        time.sleep(1.0)  # the arm goes home between commands
    end = time.time()
    heard = sorted({t for t in list(client.joint_times) if start <= t <= end})
    gaps_ms = np.diff(heard) * 1e3
    return {'start': start, 'end': end,
            'joint_state_hz': len(heard) / (end - start), 'joint_state_gap_p95_ms': float(np.percentile(gaps_ms, 95)),
            'first_setpoint_ms': first_ms, 'in_node_ms': in_node_ms, 'loop_ms': loop_ms, 'not_done': not_done,
            'seconds': end - start}


def condition_figures(phases: list[dict]) -> dict:
    seconds = sum(p['seconds'] for p in phases)
    return {
        'joint_state_hz': round(sum(p['joint_state_hz'] * p['seconds'] for p in phases) / seconds, 2),
        'joint_state_hz_in_bench_process': round(sum(p['joint_state_hz_here'] * p['seconds'] for p in phases)
                                                 / seconds, 2),
        'joint_state_gap_p95_ms': round(float(np.median([p['joint_state_gap_p95_ms'] for p in phases])), 2),
        'command_to_first_setpoint_ms': summary([v for p in phases for v in p['first_setpoint_ms']]),
        # Every command's, sorted: a ratio of medians is only as steady as the values near the median.
        'command_to_first_setpoint_ms_values': sorted(round(v, 3) for p in phases for v in p['first_setpoint_ms']),
        # Its part inside the network node (callback -> set-point published); the rest is transport
        # and wake-up.
        'command_in_network_node_ms': summary([v for p in phases for v in p['in_node_ms']]),
        'joint_state_to_setpoint_ms': summary([v for p in phases for v in p['loop_ms']]),
        'commands_not_done': sum(p['not_done'] for p in phases),
    }


def main(argv=None) -> int:
    parser = Parser(prog='icub_viewer_bench', description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=2, help='off/on pairs of phases (default 2)')
    parser.add_argument('--repeats', type=int, default=4, help='commands per phase (default 4)')
    parser.add_argument('--command', default='USE KNIFE')
    parser.add_argument('--tool', default='KNIFE')
    parser.add_argument('--log-dir', default='out/logs-bench')
    parser.add_argument('--browser-niceness', type=int, default=0, choices=range(0, 20), metavar='0..19',
                        help='niceness of the browser while its tab is open (default 0: as a user\'s); '
                             'the viewer node sets its own (its niceness parameter, 10)')
    parser.add_argument('--idle-class', action='store_true',
                        help='the viewer node and the browser in SCHED_IDLE while on: a waking graph node takes '
                             'their core at once')
    parser.add_argument('--on', default='viewer', choices=('viewer',) + KINDS,
                        help='what runs in the on phases (default: the viewer and its tab); the others find '
                             'where the cost lands (icub_tools/stand_ins.py)')
    parser.add_argument('--duty', type=float, default=0.45,
                        help='busy share of the busy-loop stand-in (default 0.45: the viewer and its tab)')
    parser.add_argument('--stamps-to', help=argparse.SUPPRESS)  # the counter process (record_joint_stamps)
    args = parser.parse_args(argv)
    if args.stamps_to:
        return record_joint_stamps(args.stamps_to)
    if args.rounds < 1 or args.repeats < 1:
        parser.error('--rounds and --repeats must be at least 1')
    dataset = json.loads(default_model().dataset.read_text())
    log_dir = Path(args.log_dir)
    log_dir.mkdir(parents=True, exist_ok=True)
    transport.use_graph_profile()
    rclpy.init()
    client = BenchClient()
    phases = {'off': [], 'on': []}
    cpu = {'viewer': [], 'browser': []}
    nodes = graph_nodes(log_dir)
    node_cpu = {condition: {name: [] for name in nodes} for condition in phases}
    counter = JointStampCounter(log_dir)
    try:
        why_not = client.place(args.tool, np.asarray(dataset['features'][args.tool], dtype=float))
        if why_not:
            print(f'icub_viewer_bench: {why_not}', file=sys.stderr)
            return 2
        client.command(args.command)  # unmeasured: DDS matching and first calls are start-up
        with headless_chromium() as browser:
            for round_ in range(args.rounds):
                for condition in ('off', 'on'):
                    print(f'icub_viewer_bench: round {round_ + 1}/{args.rounds}, viewer {condition}',
                          file=sys.stderr, flush=True)
                    viewer = stand_in = None
                    if condition == 'on' and args.on == 'viewer':
                        viewer = Viewer(browser, log_dir, args.idle_class)
                    elif condition == 'on':
                        stand_in = StandIn(args.on, args.duty, log_dir)
                    try:
                        browser_pids = processes_with(browser.profile_dir)
                        renice(browser_pids, args.browser_niceness if viewer else 0)
                        pids = [viewer.process.pid] if viewer else [stand_in.process.pid] if stand_in else []
                        before = (cpu_seconds(pids), cpu_seconds(browser_pids), time.monotonic())
                        nodes_before = {name: cpu_seconds([pid]) for name, pid in nodes.items()}
                        frames = viewer.frames() if viewer else 0
                        ticks = machine_ticks()
                        phase = measure_phase(client, args.command, args.repeats)
                        spent = time.monotonic() - before[2]
                        stolen, total = (b - a for a, b in zip(ticks, machine_ticks()))
                        phase['steal_percent'] = 100.0 * stolen / total if total else 0.0
                        for name, pid in nodes.items():
                            node_cpu[condition][name].append((cpu_seconds([pid]) - nodes_before[name]) / spent * 100)
                        if pids:
                            cpu['viewer'].append((cpu_seconds(pids) - before[0]) / spent * 100)
                        if viewer:
                            cpu['browser'].append((cpu_seconds(browser_pids) - before[1]) / spent * 100)
                            phase['page_frames_hz'] = (viewer.frames() - frames) / spent
                        # The graph's rate, as the counter process heard it; this process's beside it.
                        phase['joint_state_hz_here'] = phase['joint_state_hz']
                        phase['joint_state_hz'] = counter.rate(phase['start'], phase['end'])
                        phases[condition].append(phase)
                    finally:
                        if viewer:
                            viewer.stop()
                        if stand_in:
                            stand_in.stop()
        off, on = condition_figures(phases['off']), condition_figures(phases['on'])
        def ratio(key, stat=None):
            a, b = (on[key].get(stat), off[key].get(stat)) if stat else (on[key], off[key])
            return round(a / b, 3) if a is not None and b else None
        by_round = {condition: [p['joint_state_hz'] for p in phases[condition]] for condition in phases}
        every = lambda condition, key: [v for p in phases[condition] for v in p[key]]  # noqa: E731
        intervals = {
            'joint_state_hz': paired_ratio_interval(by_round['on'], by_round['off']),
            'command_to_first_setpoint_ms_median': ratio_interval(every('on', 'first_setpoint_ms'),
                                                                  every('off', 'first_setpoint_ms')),
            'joint_state_to_setpoint_ms_median': ratio_interval(every('on', 'loop_ms'), every('off', 'loop_ms')),
        }
        print(json.dumps({
            'command': args.command, 'rounds': args.rounds, 'repeats_per_phase': args.repeats,
            'browser_niceness': args.browser_niceness, 'idle_class': args.idle_class, 'on': args.on,
            **({'duty': args.duty} if args.on == 'busy-loop' else {}),
            'viewer_off': off, 'viewer_on': on,
            'joint_state_hz_by_round': {condition: [round(v, 2) for v in rates]
                                        for condition, rates in by_round.items()},
            # The share of the machine's CPU time the hypervisor took in each phase.
            'steal_percent_by_round': {condition: [round(p['steal_percent'], 2) for p in phases[condition]]
                                       for condition in phases},
            'on_over_off': {
                'joint_state_hz': ratio('joint_state_hz'),
                'command_to_first_setpoint_ms_median': ratio('command_to_first_setpoint_ms', 'median'),
                'joint_state_to_setpoint_ms_median': ratio('joint_state_to_setpoint_ms', 'median'),
            },
            # How sure: 95% intervals, and whether each lies within 10% of 1 (bench_stats.py).
            'on_over_off_95ci': intervals,
            'verdict_within_10_percent': {key: verdict(interval) for key, interval in intervals.items()},
            # The viewer node's share of a core, or the stand-in's.
            'viewer_cpu_percent': round(float(np.mean(cpu['viewer'])), 1),
            **({'page_frames_hz': round(float(np.mean([p['page_frames_hz'] for p in phases['on']])), 2),
                'browser_cpu_percent': round(float(np.mean(cpu['browser'])), 1)} if args.on == 'viewer' else {}),
            # Each graph node's share of a core in each condition: where the viewer's cost lands.
            'graph_node_cpu_percent': {condition: {name: round(float(np.mean(v)), 1) for name, v in shares.items() if v}
                                       for condition, shares in node_cpu.items()},
        }))
        return 0
    finally:
        counter.stop()
        client.close()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
