"""Two hosts: the bridge in one network namespace, the detector, tracker, network and
the user's client in another, joined only by a veth pair; a command executes correctly.

Discovery is set for that link (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, each side the other's
ROS_STATIC_PEERS) and FASTDDS_BUILTIN_TRANSPORTS=UDPv4, so the data really crosses the veth
(the shared-memory transport would otherwise carry it, /dev/shm being one for both). Needs root
and `ip netns`; skips, saying why, where they cannot be had. docs/reliability.md: two machines.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import time

import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT, VENV_BIN, wait_for

from icub_graph.launch import GraphConfig
from icub_ros.graph import NODES

pytestmark = pytest.mark.graph
PREFIX = f'icubt{os.getpid() % 10000}'
ROBOT_NS, BRAIN_NS = f'{PREFIX}r', f'{PREFIX}b'
ROBOT_IP, BRAIN_IP = '10.213.7.1', '10.213.7.2'


def ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


def make_link() -> str:
    """Create the two namespaces and the veth; '' or the reason it cannot be done here."""
    if os.geteuid() != 0:
        return 'network namespaces need root'
    if shutil.which('ip') is None:
        return 'no `ip` command (iproute2)'
    try:
        for ns in (ROBOT_NS, BRAIN_NS):
            ip('netns', 'add', ns)
        ip('link', 'add', f'{PREFIX}a', 'type', 'veth', 'peer', 'name', f'{PREFIX}z')
        for ns, dev, addr in ((ROBOT_NS, f'{PREFIX}a', ROBOT_IP), (BRAIN_NS, f'{PREFIX}z', BRAIN_IP)):
            ip('link', 'set', dev, 'netns', ns)
            ip('-n', ns, 'addr', 'add', f'{addr}/24', 'dev', dev)
            ip('-n', ns, 'link', 'set', dev, 'up', 'multicast', 'on')
            ip('-n', ns, 'link', 'set', 'lo', 'up')
            ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)  # DDS discovery's multicast
    except subprocess.CalledProcessError as err:
        remove_link()
        return f'cannot make network namespaces here: {" ".join(err.cmd)}: {err.stderr.strip()}'
    return ''


def remove_link() -> None:
    for ns in (ROBOT_NS, BRAIN_NS):
        ip('netns', 'del', ns, check=False)


def tx_bytes(ns: str, dev: str) -> int:
    out = subprocess.run(['ip', 'netns', 'exec', ns, 'cat', f'/sys/class/net/{dev}/statistics/tx_bytes'],
                         capture_output=True, text=True, check=True)
    return int(out.stdout)


@pytest.fixture
def link():
    reason = make_link()
    if reason:
        print(f'two-host test skipped: {reason}')
        pytest.skip(reason)
    try:
        yield
    finally:
        remove_link()


def start(ns, executable, env, log_dir, args=()):
    log = open(log_dir / f'{ns}-{executable}.log', 'w')
    command = ['ip', 'netns', 'exec', ns, str(VENV_BIN / executable), *args]
    return subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=ROOT), log


def test_the_bridge_on_one_host_and_the_rest_on_another(link, ros_env, tmp_path):
    def env_for(peer):
        return {**ros_env, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'ROS_STATIC_PEERS': peer,
                'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}
    robot_env, brain_env = env_for(BRAIN_IP), env_for(ROBOT_IP)
    config = GraphConfig(checkpoint=str(default_checkpoint()))   # as run_graph.sh starts each node
    started = [start(ROBOT_NS if name == 'icub_bridge' else BRAIN_NS, name,
                     robot_env if name == 'icub_bridge' else brain_env, tmp_path, config.arguments(name))
               for name in NODES]
    client = ['ip', 'netns', 'exec', BRAIN_NS, str(VENV_BIN / 'python'), '-m', 'icub_graph.user']

    def logs():
        return '\n'.join(f'--- {log.name}\n{open(log.name).read()[-1500:]}' for _, log in started)
    try:
        up = subprocess.run([*client, 'wait-graph', 'icub_bridge', 'object_detector', 'head_tracker',
                             'grounding_net', '--timeout', '120'], env=brain_env, capture_output=True, text=True)
        assert up.returncode == 0, up.stderr + logs()
        sent_before = tx_bytes(ROBOT_NS, f'{PREFIX}a')
        bridge_log = started[0][1].name

        def place():
            # `place` returns once the detector on this side has settled on the knife whose
            # frames crossed the link; the bridge's log says it placed it.
            placed = subprocess.run([*client, 'place', 'KNIFE', '--timeout', '60'], env=brain_env,
                                    capture_output=True)
            return placed.returncode == 0 and 'placed KNIFE' in open(bridge_log).read()
        assert wait_for(place, 120, interval=0.5), logs()
        said = None
        for _ in range(5):  # the network may not have heard the robot's first joint states yet
            said = subprocess.run([*client, 'say', 'USE KNIFE'], env=brain_env, capture_output=True,
                                  text=True, timeout=90)
            if said.returncode == 0:
                break
            time.sleep(3.0)
        assert said.returncode == 0 and 'CHOP' in said.stdout, said.stdout + said.stderr + logs()  # done as CHOP
        crossed = tx_bytes(ROBOT_NS, f'{PREFIX}a') - sent_before
        print(f'two-host test ran: USE KNIFE done as CHOP across the veth; the robot side sent {crossed / 1e6:.1f} MB')
        assert crossed > 1e6, crossed   # the camera images went over the link
    finally:
        for process, log in started:
            if process.poll() is None:
                process.send_signal(2)
        for process, log in started:
            try:
                process.wait(15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(5)
            log.close()
