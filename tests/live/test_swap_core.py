"""The hot swap's rules without ROS (grounding_net.swap): when a replaced model is taken, what
is refused (the old model keeps serving), and that a command in flight keeps its model."""
import hashlib
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from livegraph import default_checkpoint
from rosgraph import ROOT

from grounding_lab import numpy_net
from grounding_lab.data import load_dataset
from grounding_net.live import LiveNetwork
from grounding_net.runner import CommandRunner, Status
from grounding_net.swap import ModelWatch, Refused, Swapped, SwapRefused, load_checked, model_identity
from icub_sim.features import FEATURE_COUNT
from icub_sim.robot import ARM_JOINTS, NECK_JOINTS

DATASET_PATH = ROOT / 'data' / 'dataset_v1.json'
DATASET = load_dataset(DATASET_PATH)
NAMES = list(ARM_JOINTS) + list(NECK_JOINTS)


def weights_like(source_npz, target, **changes) -> None:
    """An export like `source_npz`, with some fields changed, written at `target` (in place)."""
    with np.load(source_npz, allow_pickle=False) as f:
        fields = {k: f[k] for k in f.files}
    fields.update(changes)
    np.savez(target, **fields)


def another_model(npz, target) -> None:
    """Another valid model (the shipped export holds one seed): its weights nudged by 1e-9, so
    another file and id, and the same behaviour."""
    with np.load(npz) as f:
        weights_like(npz, target, w_in=f['w_in'] + 1e-9)


def replace_atomically(target, write) -> None:
    """What a careful writer does: a whole file beside the target, then a rename over it."""
    tmp = target.with_name(f'.{target.name}.tmp.npz')
    write(tmp)
    os.replace(tmp, target)


def sha12(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:12]


@pytest.fixture
def model(tmp_path):
    """A copy of the shipped model in its own folder: (checkpoint, weights)."""
    source = default_checkpoint()
    checkpoint = tmp_path / 'model.pt'
    shutil.copyfile(source, checkpoint)
    shutil.copyfile(numpy_net.weights_path(source), tmp_path / 'model.npz')
    return checkpoint, tmp_path / 'model.npz'


@pytest.fixture
def watch_of():
    """ModelWatch(checkpoint) on the shipped data set; each load is recorded in `calls`."""
    made = []

    def make(checkpoint, calls=None, load=None):
        def checked():
            if calls is not None:
                calls.append(model_identity(checkpoint))
            return load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
        made.append(ModelWatch(checkpoint, load or checked, model_identity(checkpoint)))
        return made[-1]
    yield make
    for watch in made:
        watch.close()


def test_a_renamed_model_is_taken_after_one_quiet_poll(model, watch_of):
    checkpoint, npz = model
    watch = watch_of(checkpoint)
    assert watch.poll() is None                     # nothing replaced
    before = sha12(npz)
    replace_atomically(npz, lambda tmp: another_model(npz, tmp))
    assert watch.poll() is None                     # just changed: a writer may be between its files
    swapped = watch.poll()
    assert isinstance(swapped, Swapped), swapped
    assert swapped.live.model == sha12(npz) != before
    assert watch.poll() is None                     # decided once


@pytest.mark.parametrize('change, reason', [
    (lambda npz, tmp: weights_like(npz, tmp, lexicon_sha256='0' * 64), 'another lexicon'),
    (lambda npz, tmp: tmp.write_bytes(b'not a zip file'), 'corrupt'),
    (lambda npz, tmp: weights_like(npz, tmp, format='something-else'), 'not a grounding-net-weights file'),
], ids=['another lexicon', 'corrupt', 'another kind'])
def test_a_bad_model_is_refused_once_and_the_old_keeps_serving(model, change, reason, watch_of):
    checkpoint, npz = model
    watch = watch_of(checkpoint)
    replace_atomically(npz, lambda tmp: change(npz, tmp))
    assert watch.poll() is None
    refused = watch.poll()
    assert isinstance(refused, Refused) and reason in refused.reason, refused
    assert '\n' not in refused.reason                # one warning line
    assert [watch.poll() for _ in range(3)] == [None] * 3   # not retried until replaced again
    replace_atomically(npz, lambda tmp: shutil.copyfile(numpy_net.weights_path(default_checkpoint()), tmp))
    watch.poll()
    assert isinstance(watch.poll(), Swapped)       # a good one after it is taken


def test_widths_that_do_not_fit_the_graph_are_refused(model):
    checkpoint, _ = model
    with pytest.raises(SwapRefused, match=f'{FEATURE_COUNT} features, the graph has 7 and {FEATURE_COUNT - 1}'):
        load_checked(checkpoint, 'best', DATASET, 7, FEATURE_COUNT - 1)


def test_a_seed_the_model_lacks_is_refused(model):
    checkpoint, _ = model
    with pytest.raises(SwapRefused, match='not 999'):
        load_checked(checkpoint, 999, DATASET, len(ARM_JOINTS), FEATURE_COUNT)


def carried(checkpoint, **changes):
    data = json.loads(DATASET_PATH.read_text())
    data.update(changes)
    checkpoint.with_suffix('.dataset.json').write_text(json.dumps(data))


def test_a_model_of_another_lexicon_runs_with_the_data_set_it_carries(model):
    checkpoint, npz = model
    grown_sha = 'a' * 64
    weights_like(npz, npz, lexicon_sha256=grown_sha)
    with pytest.raises(SwapRefused, match='no data set model.dataset.json beside it'):
        load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
    carried(checkpoint, lexicon_sha256='b' * 64)
    with pytest.raises(SwapRefused, match='of another lexicon than its weights'):
        load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
    carried(checkpoint, lexicon_sha256=grown_sha)
    live = load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
    assert live.net.lexicon_sha256 == grown_sha and set(live.references) == set(LiveNetwork.from_files(
        default_checkpoint(), DATASET).references)
    # A lexicon without a word of the running data set would break the old commands.
    running = dict(DATASET, action_words=[*DATASET['action_words'], 'JUGGLE'])
    with pytest.raises(SwapRefused, match='lacks JUGGLE'):
        load_checked(checkpoint, 'best', running, len(ARM_JOINTS), FEATURE_COUNT)


def write_in_place(path, data: bytes) -> None:
    """A careless writer: the same file (inode) truncated and rewritten."""
    with open(path, 'r+b') as f:
        f.truncate(0)
        f.write(data)


def test_a_half_written_file_is_never_loaded(model, tmp_path, watch_of):
    checkpoint, npz = model
    calls = []
    watch = watch_of(checkpoint, calls)
    new = tmp_path / 'new.npz'
    another_model(npz, new)
    whole = new.read_bytes()
    for part in (whole[:len(whole) // 2], whole):   # half-written, then written to the end
        write_in_place(npz, part)
        assert watch.poll() is None
        refused = watch.poll()
        assert isinstance(refused, Refused) and 'changed in place' in refused.reason, refused
    assert calls == [], 'a file written in place was read'
    # A writer that made a new file at the path but stopped half-way: read, refused as corrupt.
    npz.unlink()
    npz.write_bytes(whole[:len(whole) // 2])
    watch.poll()
    refused = watch.poll()
    assert isinstance(refused, Refused) and 'corrupt' in refused.reason, refused
    write_in_place(npz, whole)                       # and its completion is in place: refused too
    watch.poll()
    assert 'changed in place' in watch.poll().reason
    assert len(calls) == 1


def test_a_model_replaced_while_it_loads_waits_for_the_next_poll(model, watch_of):
    checkpoint, npz = model
    first = [True]

    def load():
        live = load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
        if first:   # a second rename lands during the first load
            replace_atomically(npz, lambda tmp: shutil.copyfile(numpy_net.weights_path(default_checkpoint()), tmp))
            first.clear()
        return live

    watch = watch_of(checkpoint, load=load)
    replace_atomically(npz, lambda tmp: another_model(npz, tmp))
    assert [watch.poll(), watch.poll(), watch.poll()] == [None, None, None]
    swapped = watch.poll()
    assert isinstance(swapped, Swapped) and swapped.live.model == sha12(npz)


def test_only_the_checkpoint_replaced_is_said_and_changes_nothing(model, watch_of):
    checkpoint, _ = model
    watch = watch_of(checkpoint)
    replace_atomically(checkpoint, lambda tmp: shutil.copyfile(default_checkpoint(), tmp))
    watch.poll()
    refused = watch.poll()
    assert isinstance(refused, Refused) and 'not its weights' in refused.reason


def hear(runner, now, arm):
    return runner.on_joint_state(now, NAMES, [*arm, 0.0, 0.0, 0.0], stamp_ns=int(now * 1e9))


def run_to_end(runner, now):
    effects = []
    for _ in range(100):   # 12 steps and the finish; bounded
        if runner.execution is None:
            break
        now += 0.3
        effects += hear(runner, now, runner.execution.setpoints[-1])
    return effects, now


def test_a_command_in_flight_finishes_on_its_model_and_the_next_uses_the_new(model):
    checkpoint, npz = model
    old = LiveNetwork.from_files(checkpoint, DATASET)
    another_model(npz, npz)
    new = load_checked(checkpoint, 'best', DATASET, len(ARM_JOINTS), FEATURE_COUNT)
    assert old.model != new.model
    runner = CommandRunner(old, ARM_JOINTS)
    runner.on_features(0.0, DATASET['features']['KNIFE'])
    hear(runner, 0.0, old.home)
    first = runner.on_command(0.1, 'USE KNIFE')
    runner.swap(new)                                 # between two steps
    rest, now = run_to_end(runner, 0.1)
    ran = [e for e in first + rest if isinstance(e, Status)]
    assert ran[-1].state == 'done' and {s.fields['model'] for s in ran} == {old.model}, ran
    runner.on_features(now, DATASET['features']['KNIFE'])
    second = runner.on_command(now + 0.1, 'USE KNIFE')
    assert runner.execution.network is new
    assert {s.fields['model'] for s in second if isinstance(s, Status)} == {new.model}
    # An abort names the model it ran on too.
    runner.swap(old)
    runner.on_tick(now + 4.9)                        # a tick just before: not a stalled caller
    aborted = runner.on_tick(now + 5.0)
    assert [(s.state, s.fields['model']) for s in aborted] == [('aborted', new.model)]


def test_the_swap_core_imports_no_ros():
    code = 'import sys, grounding_net.swap; print(sorted(m for m in sys.modules if m.startswith("rclpy")))'
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == '[]'
