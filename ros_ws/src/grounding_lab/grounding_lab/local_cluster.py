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
        ray = str(Path(sys.executable).with_name("ray"))
        self.env = env
        self.temp = tempfile.mkdtemp(prefix="gs-", dir="/tmp")     # short: Ray's socket paths have a limit
        self.address = f"127.0.0.1:{free_port()}"
        common = ["--num-cpus", str(cpus), "--block", "--disable-usage-stats"]
        self.processes = [self._start([ray, "start", "--head", "--port", self.address.split(":")[1],
                                       "--temp-dir", self.temp, "--include-dashboard=false", *common])]
        # the other nodes wait for the head's GCS by themselves
        self.processes += [self._start([ray, "start", "--address", self.address, *common]) for _ in range(nodes - 1)]
        self.node_ids = self.wait_for_nodes(nodes)

    def _start(self, command):
        return subprocess.Popen(command, env=self.env, start_new_session=True, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)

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
            self.stop()
            raise RuntimeError(f"the local Ray cluster has {len(ids)} of {n} nodes: {r.stderr[-1500:]}")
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
