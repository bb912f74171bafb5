"""The supervised graph as a user runs it: scripts/run_graph.sh in a process group of its own.

For the soak and the supervision tests, which signal it as a terminal's Ctrl-C does and read
back what the supervisor said (the nodes' PIDs, their restarts and deaths).
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

from icub_ros.paths import CHECKOUT as ROOT


class GraphProcess:
    """scripts/run_graph.sh as a process group of its own, as a terminal would start it."""

    def __init__(self, env: dict, log_dir: Path, args=('--no-setup',)):
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.ready = self.log_dir / 'ready'
        self.ready.unlink(missing_ok=True)
        env = {**env, 'GRAPH_LOG_DIR': str(self.log_dir), 'GRAPH_READY_FILE': str(self.ready)}
        self.out_path = self.log_dir / 'run_graph.out'
        self._out = open(self.out_path, 'w')
        self.process = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_graph.sh'), *args], env=env,
                                        stdout=self._out, stderr=subprocess.STDOUT, cwd=ROOT,
                                        start_new_session=True)

    def wait_ready(self, timeout: float = 120.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.process.poll() is None:
            if self.ready.exists():
                return True
            time.sleep(0.2)
        return False

    def output(self) -> str:
        if not self._out.closed:
            self._out.flush()
        return self.out_path.read_text(errors='replace')

    def node_log(self, name: str) -> str:
        path = self.log_dir / f'{name}.log'
        return path.read_text(errors='replace') if path.exists() else ''

    def logs(self, tail: int = 2500) -> str:
        names = sorted(p.stem for p in self.log_dir.glob('*.log'))
        return '\n'.join([f'--- run_graph\n{self.output()[-tail:]}'] +
                         [f'--- {n}\n{self.node_log(n)[-tail:]}' for n in names])

    def pid_of(self, name: str) -> int | None:
        pids = re.findall(rf'started {re.escape(name)} \(pid (\d+)', self.output())
        return int(pids[-1]) if pids else None

    def restarts(self) -> int:
        return len(re.findall(r'; restart \d+ of', self.output()))

    def crashes(self) -> int:
        """Nodes that died (a non-zero status or a signal), as run_graph.sh logged them."""
        return len(re.findall(r'exited \(status [1-9]', self.output()))

    def signal_group(self, sig=signal.SIGINT) -> None:
        os.killpg(self.process.pid, sig)

    def stop(self, sig=signal.SIGINT, again_after: float | None = 0.3, timeout: float = 30.0) -> int:
        """Stop it as a terminal's Ctrl-C does: `sig` to the whole process group, and (the
        impatient user) once more during the shutdown."""
        if self.process.poll() is None:
            try:
                self.signal_group(sig)
                if again_after is not None:
                    time.sleep(again_after)
                    self.signal_group(sig)
                self.process.wait(timeout)
            except ProcessLookupError:
                pass
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(5)
        self._out.close()
        return self.process.returncode
