"""The hot swap on the live graph: a checkpoint renamed over the running one is taken by the
next command, with no node restart; one written in place is never loaded."""
import hashlib
import os
import shutil

import numpy as np
import pytest
from livegraph import LiveGraph, default_checkpoint
from rosgraph import ROOT, wait_for

from grounding_lab import numpy_net
from grounding_lab.data import load_dataset

pytestmark = pytest.mark.graph
KNIFE = load_dataset(ROOT / 'data' / 'dataset_v1.json')['features']['KNIFE']


def sha12(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


def nudged(npz, target) -> None:
    """Another valid model: the shipped weights nudged by 1e-9 (another file, the same behaviour)."""
    with np.load(npz, allow_pickle=False) as f:
        fields = {k: f[k] for k in f.files}
    np.savez(target, **dict(fields, w_in=fields['w_in'] + 1e-9))


def models_of(statuses) -> set:
    return {s.get('model') for s in statuses}


def test_a_renamed_checkpoint_runs_from_the_next_command_without_a_restart(ros_env, ros_context, tmp_path):
    source = default_checkpoint()
    checkpoint, npz = tmp_path / 'model' / 'default.pt', tmp_path / 'model' / 'default.npz'
    checkpoint.parent.mkdir()
    shutil.copyfile(source, checkpoint)
    shutil.copyfile(numpy_net.weights_path(source), npz)
    old = sha12(npz)
    graph = LiveGraph(ros_env, checkpoint, tmp_path / 'logs')
    log = graph.graph.log_path('grounding_net')
    try:
        graph.wait_until_up()
        pid = graph.graph.pid_of('grounding_net')
        graph.place('KNIFE', KNIFE)
        first = graph.say('USE KNIFE')
        assert first[-1]['state'] == 'done' and models_of(first) == {old}, first

        # A careless writer truncates the running file and leaves it half-written: refused.
        whole = npz.read_bytes()
        with open(npz, 'r+b') as f:
            f.truncate(0)
            f.write(whole[:len(whole) // 2])
        assert wait_for(lambda: 'changed in place' in log.read_text(), 10), graph.logs()
        kept = graph.say('USE KNIFE')
        assert kept[-1]['state'] == 'done' and models_of(kept) == {old}, kept

        # A careful one writes a whole file beside it and renames it over the path: taken.
        tmp = npz.with_name('.default.npz.tmp.npz')
        nudged(numpy_net.weights_path(source), tmp)
        os.replace(tmp, npz)
        new = sha12(npz)
        assert wait_for(lambda: f'model {new} loaded' in log.read_text(), 10), graph.logs()
        second = graph.say('USE KNIFE')
        assert second[-1]['state'] == 'done' and models_of(second) == {new}, second
        assert graph.alive() and graph.graph.pid_of('grounding_net') == pid   # no restart
    finally:
        graph.close()
