"""A Ray cluster of separate node processes on this machine: a head and more nodes, each
`ray start --block` in a process group of its own, all in one private temp dir. The multi-node
test and the sweep benchmark run sweeps on it; a lab's cluster is started by its own tooling.

Each node is stopped through its own process group, never by `ray stop` (which stops every Ray
on the machine, other users' too).
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

START_TIMEOUT_S = 120


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def alive(pgid):
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


def stop_group(proc, grace_s=2.0):
    """SIGTERM, then SIGKILL after grace_s, to a process group started here; -> whether it is gone."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        if not alive(proc.pid):
            break
        os.killpg(proc.pid, sig)
        for _ in range(int(grace_s * 10)):
            if not alive(proc.pid):
                break
            time.sleep(0.1)
    proc.wait(timeout=10)
    return not alive(proc.pid)


def processes_mentioning(text):
    """PIDs whose command line names `text` (a private temp dir): what a stop would leave behind."""
    found = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if text.encode() in cmdline.read_bytes():
                found.append(int(cmdline.parent.name))
        except OSError:
            pass
    return found


class LocalCluster:
    """nodes processes of cpus CPUs each; .address to join, .node_ids[0] the head's (8 digits)."""

    def __init__(self, nodes=2, cpus=1, env=None):
        self.ray = str(Path(sys.executable).with_name("ray"))
        self.env = env
        self.temp = tempfile.mkdtemp(prefix="gs-", dir="/tmp")     # short: Ray's socket paths have a limit
        self.common = ["--num-cpus", str(cpus), "--block", "--disable-usage-stats"]
        self.processes = []
        self.address = self._start_head()
        # the other nodes wait for the head's GCS by themselves
        self.processes += [self._start([self.ray, "start", "--address", self.address, *self.common], f"node{i}")
                           for i in range(1, nodes)]
        self.node_ids = self.wait_for_nodes(nodes)

    def _start_head(self, tries=3):
        """The head's address once its GCS port takes connections. A head that exits at once (its
        port taken between free_port and its bind, seen under load) is started again on another."""
        for attempt in range(1, tries + 1):
            port = free_port()
            head = self._start([self.ray, "start", "--head", "--port", str(port), "--temp-dir", self.temp,
                                "--include-dashboard=false", *self.common], f"head{attempt}")
            deadline = time.monotonic() + START_TIMEOUT_S
            while head.poll() is None and time.monotonic() < deadline:
                try:
                    socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
                    self.processes.append(head)
                    return f"127.0.0.1:{port}"
                except OSError:
                    time.sleep(0.5)
            stop_group(head)
        logs = self.log_tail("head")
        self.stop()
        raise RuntimeError(f"the local Ray head did not start ({tries} tries): {logs}")

    def _start(self, command, name):
        with open(Path(self.temp) / f"{name}.log", "wb") as log:   # the child keeps its own descriptor
            return subprocess.Popen(command, env=self.env, start_new_session=True, stdout=log,
                                    stderr=subprocess.STDOUT)

    def log_tail(self, prefix, chars=1500):
        logs = sorted(Path(self.temp).glob(f"{prefix}*.log"))
        return " | ".join(f"{p.name}: {p.read_text(errors='replace')[-chars:]}" for p in logs) or "no log"

    def wait_for_nodes(self, n):
        """The alive nodes' ids once there are n, the head's first."""
        code = ("import ray, time, json\n"
                "t = time.time()\n"
                f"while time.time() - t < {START_TIMEOUT_S}:\n"
                "    try:\n"
                f"        ray.init(address={self.address!r}, log_to_driver=False, configure_logging=False)\n"
                "        break\n"
                "    except ConnectionError:\n"
                "        time.sleep(0.5)\n"
                f"while len([x for x in ray.nodes() if x['Alive']]) < {n} and time.time() - t < {START_TIMEOUT_S}:\n"
                "    time.sleep(0.3)\n"
                "nodes = sorted((x for x in ray.nodes() if x['Alive']),\n"
                "               key=lambda x: 'node:__internal_head__' not in x['Resources'])\n"
                "print(json.dumps([x['NodeID'][:8] for x in nodes]))\n")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=self.env,
                           timeout=START_TIMEOUT_S + 60)
        try:
            ids = json.loads(r.stdout.strip().splitlines()[-1])
        except (IndexError, ValueError):
            ids = []
        if len(ids) != n:
            logs = self.log_tail("")
            self.stop()
            raise RuntimeError(f"the local Ray cluster has {len(ids)} of {n} nodes: {r.stderr[-1500:]} {logs}")
        return ids

    def kill_node(self, i):
        """Node i (not the head) dies: its whole process group, at once."""
        assert i > 0, "the head holds the cluster's state"
        os.killpg(self.processes[i].pid, signal.SIGKILL)
        return stop_group(self.processes[i])

    def stop(self):
        """-> whether every process of the cluster is gone."""
        gone = [stop_group(p) for p in reversed(self.processes)]
        left = processes_mentioning(self.temp)
        if not left:
            shutil.rmtree(self.temp, ignore_errors=True)
        return all(gone) and not left
