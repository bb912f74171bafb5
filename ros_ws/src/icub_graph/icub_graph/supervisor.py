"""The graph's node processes: started, restarted after a death, stopped by their own PIDs.

The one supervisor, as a launch file's respawn would do it. A node that dies is restarted after a
backoff (1 s, doubling to 30 s; reset once the node has run 60 s), at most max_restarts times;
a node past its restarts stops the graph. A node that exits 0 was stopped on purpose and is not
restarted. With max_restarts None nothing is restarted (a test that kills a node on purpose).
stop() sends SIGINT (the node's clean shutdown path, icub_ros.node_main) to each node's own PID
and SIGKILL to one that has not stopped in 10 s. What it does is said in lines that start with
`run_graph:` (its log, which the soak and the benchmarks read back for PIDs and restarts).
"""
from __future__ import annotations

import datetime
import os
import signal
import subprocess
import time
from pathlib import Path

from .launch import GraphConfig, executable

BACKOFF_FIRST_S = 1.0
BACKOFF_MAX_S = 30.0
HEALTHY_AFTER_S = 60.0
STOP_TIMEOUT_S = 10.0


def exit_status(returncode: int) -> int:
    """A process's status as a shell says it: 128 + N for a death by signal N (137: SIGKILL)."""
    return 128 - returncode if returncode < 0 else returncode


class NodeProcess:
    """One node (or any program) as a subprocess, its output in a log file; stopped by its PID."""

    def __init__(self, executable_name: str, env: dict, args=(), log_dir: Path | None = None,
                 name: str | None = None, new_session: bool = False, log_path: Path | None = None,
                 cwd: Path | None = None):
        self.name = name or Path(executable_name).name
        log_dir = Path(log_dir or '/tmp')
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = Path(log_path or log_dir / f'{self.name}-{os.getpid()}-{time.monotonic_ns()}.log')
        self._log = open(self.log_path, 'a')
        self.started_at = time.monotonic()
        # new_session: a process group of its own, to be signalled as a terminal does (killpg)
        self.process = subprocess.Popen([executable(executable_name), *args], env=env, stdout=self._log,
                                        stderr=subprocess.STDOUT, cwd=cwd, start_new_session=new_session)

    @property
    def pid(self) -> int:
        return self.process.pid

    def alive(self) -> bool:
        return self.process.poll() is None

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors='replace')

    def signal(self, sig: int) -> None:
        if self.alive():
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, then SIGKILL if it has not stopped within `timeout` s; its exit status."""
        self.signal(signal.SIGINT)
        try:
            self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(5)
        self._log.close()
        return self.process.returncode


class Supervisor:
    """The nodes of one graph (`nodes`, in start order), each with its command line from `config`."""

    def __init__(self, config: GraphConfig, env: dict, log_dir: Path, nodes=None,
                 max_restarts: int | None = 5, say=print, cwd: Path | None = None):
        # nodes None: the config's (NODES, or the real robot's adapter in the bridge's place)
        self.config, self.env, self.nodes = config, dict(env), tuple(config.nodes() if nodes is None else nodes)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.max_restarts, self.say, self.cwd = max_restarts, say, cwd
        self.processes: dict[str, NodeProcess] = {}
        self.restarts = {name: 0 for name in self.nodes}
        self.backoff = {name: BACKOFF_FIRST_S for name in self.nodes}
        self.restart_due: dict[str, float] = {}   # node -> monotonic time of its restart
        self.crashes = 0
        self.failed: str | None = None            # why the graph had to stop, once it had to

    def log_path(self, name: str) -> Path:
        return self.log_dir / f'{name}.log'

    def start(self) -> None:
        for name in self.nodes:
            self.log_path(name).write_text('')  # a fresh log per run; restarts append to it
            self._start(name)

    def _start(self, name: str) -> None:
        process = NodeProcess(name, self.env, self.config.arguments(name), name=name,
                              log_path=self.log_path(name), cwd=self.cwd)
        self.processes[name] = process
        self.say(f'run_graph: started {name} (pid {process.pid}, log {process.log_path})')

    def pid_of(self, name: str) -> int | None:
        process = self.processes.get(name)
        return process.pid if process else None

    def alive(self) -> bool:
        return all(p.alive() for p in self.processes.values())

    def logs(self, tail: int = 3000) -> str:
        return '\n'.join(f'--- {name} (alive={p.alive()}) ---\n{p.log()[-tail:]}' for name, p in self.processes.items())

    def poll(self) -> bool:
        """Look after the nodes once: note deaths, restart those due. False once the graph
        must stop (a node past its restarts) or every node has stopped on purpose."""
        now = time.monotonic()
        for name, process in list(self.processes.items()):
            if name in self.restart_due or process.alive():
                continue
            status, ran = exit_status(process.process.returncode), int(now - process.started_at)
            if status == 0:
                self.say(f'run_graph: {name} stopped (status 0) after {ran} s; not restarted')
                del self.processes[name]
                continue
            self.crashes += 1
            if self.max_restarts is None:
                self.restart_due[name] = float('inf')   # noted, left dead
                self.say(f'run_graph: {name} exited (status {status}) after {ran} s; not supervised')
                continue
            if ran >= HEALTHY_AFTER_S:
                self.backoff[name] = BACKOFF_FIRST_S
            if self.restarts[name] >= self.max_restarts:
                self.failed = (f'run_graph: {name} exited (status {status}) after {ran} s, and has been restarted '
                               f'{self.restarts[name]} times (--max-restarts {self.max_restarts}); stopping the '
                               f'graph; see {process.log_path}')
                self.say(self.failed)
                return False
            self.restarts[name] += 1
            self.say(f'run_graph: {name} exited (status {status}) after {ran} s; restart {self.restarts[name]} of '
                     f'{self.max_restarts} in {self.backoff[name]:.0f} s')
            with open(self.log_path(name), 'a') as log:
                log.write(f'--- run_graph: restart {self.restarts[name]} of {name} '
                          f'({datetime.datetime.now().astimezone().isoformat(timespec="seconds")}) ---\n')
            self.restart_due[name] = now + self.backoff[name]
            self.backoff[name] = min(self.backoff[name] * 2, BACKOFF_MAX_S)
        for name, due in list(self.restart_due.items()):
            if due <= now:
                del self.restart_due[name]
                self._start(name)
        if not self.processes:
            self.say('run_graph: every node has stopped')
            return False
        return True

    def stop(self) -> None:
        """SIGINT to every node at once, then each waited for (SIGKILL after 10 s)."""
        for process in self.processes.values():
            process.signal(signal.SIGINT)
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for name, process in self.processes.items():
            try:
                process.process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.say(f'run_graph: {name} (pid {process.pid}) did not stop in {STOP_TIMEOUT_S:.0f} s; killing it')
            process.stop(timeout=0.0 if process.alive() else 5.0)
        self.restart_due.clear()
