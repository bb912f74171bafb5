"""The live node's numpy step against the torch model, the export beside the checkpoint, and
a live node that imports no torch."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from grounding_lab import checkpoint, data, model, numpy_net
from grounding_lab.seed import init_weights

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "models" / "default.pt"


def test_numpy_step_equals_torch_forward():
    w_in, w_out = init_weights([5], 13, 2.0, torch.float64)          # big weights: no flat sigmoid
    x = torch.rand(200, data.N_IN, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    y_t, h_t = model.forward(w_in[0], w_out[0], x)
    y_n, h_n = numpy_net.step(w_in[0].numpy(), w_out[0].numpy(), x.numpy())
    np.testing.assert_allclose(y_n, y_t.numpy(), rtol=0, atol=1e-13)
    np.testing.assert_allclose(h_n, h_t.numpy(), rtol=0, atol=1e-13)


def test_shipped_export_is_the_shipped_checkpoint():
    blob = checkpoint.read(SHIPPED)
    for seed in (blob["seeds"][0], blob["best_seed"]):
        net = numpy_net.load(SHIPPED, seed)
        k = blob["seeds"].index(seed)
        assert np.array_equal(net.w_in, blob["stages"][2]["w_in"][k].double().numpy())
        assert np.array_equal(net.w_out, blob["stages"][2]["w_out"][k].double().numpy())
    assert numpy_net.load(SHIPPED).seed == blob["best_seed"]
    assert np.array_equal(net.lower, blob["normalisation"]["lower"])


def test_numpy_closed_loop_equals_torch_rollout(data_path):
    ds = data.load_dataset(data_path)
    torch_net, _, _, _ = checkpoint.load(SHIPPED)
    net = numpy_net.load(SHIPPED)
    aw, ow = data.one_hot(ds["action_words"], "USE"), data.one_hot(ds["object_words"], "KNIFE")
    features = np.asarray(ds["features"]["KNIFE"])
    joints0 = np.full(7, 0.4)
    y_t, _ = torch_net.rollout(aw, ow, features, joints0)
    state, joints, outs = np.full(7, 0.5), joints0, []
    for _ in range(data.STEPS):
        y, _ = net.step(np.concatenate([aw, joints, ow, features, state]))
        outs.append(y)
        state = joints = y[data.OUT_JOINTS]
    np.testing.assert_allclose(np.array(outs), y_t.double().numpy(), rtol=0, atol=1e-12)


def test_bad_exports_are_refused_with_the_reason(tmp_path, tiny_run):
    out, _ = tiny_run
    with pytest.raises(numpy_net.CheckpointError, match="does not exist"):
        numpy_net.load(tmp_path / "absent.pt")
    (tmp_path / "corrupt.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(numpy_net.CheckpointError, match="corrupt"):
        numpy_net.load(tmp_path / "corrupt.pt")
    lone = tmp_path / "lone.pt"
    lone.write_bytes((out / "best.pt").read_bytes())
    with pytest.raises(numpy_net.CheckpointError, match="no exported weights .*lone.npz"):
        numpy_net.load(lone)
    assert numpy_net.load(out / "checkpoint.pt").seed == checkpoint.read(out / "checkpoint.pt")["best_seed"]
    with pytest.raises(numpy_net.CheckpointError, match="another lexicon"):
        numpy_net.load(out / "checkpoint.pt", lexicon_sha256="0" * 64)
    with pytest.raises(numpy_net.CheckpointError, match="not 99"):
        numpy_net.load(out / "checkpoint.pt", 99)
    (tmp_path / "garbage.npz").write_bytes(b"garbage")
    with pytest.raises(numpy_net.CheckpointError, match="corrupt"):
        numpy_net.load(tmp_path / "garbage.npz")


@pytest.mark.parametrize("module", ["grounding_net.node", "grounding_net.live"])
def test_the_live_node_imports_no_torch(module):
    code = f"import sys, {module}; print('torch' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "False", f"{module} pulled in torch"
