"""Supervision and honest endings on the whole graph as run_graph.sh runs it.

One run_graph.sh for the module, in a process group of its own. The bridge is killed during a
command: the command ends `aborted`, never `done`; the bridge is restarted and a command
executes correctly soon after it is back. Each other node is killed once and comes back. A
short soak runs on the result, and Ctrl-C (twice, to the group) stops it all with status 0,
no traceback and no "a node exited"."""
from __future__ import annotations

import os
import re
import signal
import time

import pytest
from rosgraph import ROOT, wait_for

from grounding_lab.data import load_dataset
from icub_graph.process import GraphProcess
from icub_ros.graph import NODES
from icub_tools.soak import Talker, soak

pytestmark = pytest.mark.graph
DATASET_PATH = ROOT / 'data' / 'dataset_v1.json'
ACTION = {(s['action_word'], s['object_word']): s['action'] for s in load_dataset(DATASET_PATH)['sequences']
          if s['stage'] in (2, 3)}


@pytest.fixture(scope='module')
def supervised(ros_env, ros_context, tmp_path_factory):
    graph = GraphProcess(ros_env, tmp_path_factory.mktemp('supervised'))
    talker = None
    try:
        assert graph.wait_ready(150), graph.logs()
        talker = Talker('supervision_test')
        assert talker.wait_wired(60), graph.logs()
        yield graph, talker
    finally:
        if talker is not None:
            talker.close()
        graph.stop()


def place_and_say(talker, tool, action_word, tag, timeout=40.0):
    talker.place_now(tool)   # and say at once: the network waits for the detector itself
    return talker.say(f'{action_word} [{tag}] {tool}', timeout)


def test_a_command_whose_bridge_dies_is_aborted_and_the_restarted_bridge_executes_the_next(supervised):
    graph, talker = supervised
    bridge = graph.pid_of('icub_bridge')
    text = 'USE [bridge killed] KNIFE'
    talker.place_now('KNIFE')
    after = talker.send(text)
    mine = lambda: talker.statuses_of(text, after)
    assert wait_for(lambda: any(s['state'] == 'executing' for s in mine()), 30), mine()
    time.sleep(1.2)
    os.kill(bridge, signal.SIGKILL)
    final = wait_for(lambda: [s for s in mine() if s['state'] in ('done', 'aborted', 'rejected')], 10)
    assert final and final[0]['state'] == 'aborted', mine()
    assert 'joint states' in final[0]['reason']
    aborted_at = final[0]['stamp']
    executing_after = [s for s in mine() if s['state'] == 'executing' and s['stamp'] > aborted_at]
    assert not executing_after, 'a step went out after the abort'
    # Restarted by run_graph.sh, logged; 'ready' once the network hears the new bridge.
    readies = talker.ready_count()
    assert wait_for(lambda: 'icub_bridge exited' in graph.output() and graph.pid_of('icub_bridge') != bridge, 30)
    assert wait_for(lambda: talker.ready_count() > readies, 90), graph.logs()
    # Back: its joint states reach the network ('ready') and its camera the detector again
    # (features; its render workers start after the joint stream).
    heard = time.monotonic()
    assert wait_for(lambda: talker.features and talker.features[-1][0] > heard, 60), graph.logs()
    back_at = time.time()   # the network's stamps are on this clock
    # The new bridge's reader of sim/object is discovered some time after its streams are
    # heard; a placement published before that reaches the network only (a scene change to
    # an empty table). Place until the new bridge itself says it placed the tool.
    placed_before = graph.node_log('icub_bridge').count('placed KNIFE')  # restarts append to the log
    placed = lambda: graph.node_log('icub_bridge').count('placed KNIFE') > placed_before
    assert wait_for(lambda: talker.place_now('KNIFE') or wait_for(placed, 2.0), 30), graph.logs()
    statuses = place_and_say(talker, 'KNIFE', 'CHOP', 'after restart')
    assert statuses and statuses[0]['state'] == 'accepted', (statuses, graph.logs())
    assert statuses[-1]['state'] == 'done' and statuses[-1]['nearest_action'] == 'CHOP', statuses
    accepted_after = statuses[0]['stamp'] - back_at
    print(f'accepted {accepted_after:.2f} s after the bridge was back, done after {time.time() - back_at:.1f} s')
    assert accepted_after < 5.0


@pytest.mark.parametrize('name', [n for n in NODES if n != 'icub_bridge'])
def test_a_killed_node_is_restarted_and_the_graph_works_again(supervised, name):
    graph, talker = supervised
    pid = graph.pid_of(name)
    restarts = graph.restarts()
    os.kill(pid, signal.SIGKILL)
    assert wait_for(lambda: graph.restarts() > restarts and graph.pid_of(name) != pid, 30), graph.output()
    assert re.search(rf'{name} exited \(status 137\) after \d+ s; restart \d+ of \d+ in \d+ s', graph.output())
    new_pid = graph.pid_of(name)
    # Back: the graph executes a command (the network's restart is 'ready' again first).
    deadline = time.monotonic() + 90
    statuses = []
    while time.monotonic() < deadline:
        statuses = place_and_say(talker, 'SAW', 'CUT', f'after {name} restart {time.monotonic():.0f}')
        if statuses and statuses[-1]['state'] == 'done':
            break
        time.sleep(2.0)   # not up yet (rejected: no tool in view, no joint states...): try again
    assert statuses and statuses[-1]['state'] == 'done' and statuses[-1]['nearest_action'] == 'CUT', (
        statuses, graph.logs())
    assert os.path.exists(f'/proc/{new_pid}')


def test_a_short_soak_on_the_restarted_graph(supervised):
    graph, talker = supervised
    counts = soak(talker, 6, seed=1, invalid_fraction=0.3, dataset_path=DATASET_PATH)
    print(counts)
    assert counts['wrong'] == counts['unanswered'] == 0, counts
    # every command done right, rejected as invalid, or refused because its tool was not seen
    # (a random spot out of view: soak.judge); at least one valid command done right
    assert counts['done'] + counts['rejected'] + counts['unseen'] == counts['commands'], counts
    assert counts['done'] >= 1, counts


def test_ctrl_c_stops_the_supervised_graph_cleanly(supervised):
    graph, talker = supervised
    pids = [graph.pid_of(n) for n in NODES]
    crashes = graph.crashes()
    status = graph.stop(signal.SIGINT, again_after=0.3)   # the terminal's SIGINT to the group, twice
    output = graph.output()
    assert status == 0, output
    assert 'run_graph: stopped' in output and 'a node exited' not in output
    assert graph.crashes() == crashes, output            # no node died of the stop itself
    assert not [p for p in pids if os.path.exists(f'/proc/{p}') and 'zombie' not in open(f'/proc/{p}/status').read()]
    for name in NODES:
        log = graph.node_log(name)
        # Tracebacks of the nodes this module killed on purpose stay in their logs; none after.
        tail = log.split('--- run_graph: restart')[-1]
        assert 'Traceback' not in tail and 'RCLError' not in tail, f'{name}:\n{tail[-3000:]}'
