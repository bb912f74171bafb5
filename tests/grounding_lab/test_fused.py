"""The fused C++ trainer against the torch trainer and the autograd reference, and batches
that mix pattern sets and learning rates."""
from dataclasses import replace

import numpy as np
import pytest
import torch

from grounding_lab import data, fused, reference, trainer
from grounding_lab.config import get_preset
from grounding_lab.patterns import build_patterns
from grounding_lab.seed import init_weights

pytestmark = pytest.mark.skipif(not fused.available(), reason="no C++ compiler: the fused trainer cannot be built")


def patterns_for(data_path, preset, stages, **kw):
    config = replace(get_preset(preset, data_path=str(data_path)), dtype="float64", **kw)
    ds = data.load_dataset(config.data_path)
    lo, hi = data.normalisation_limits(ds, config)
    return build_patterns(ds, data.stage_sequences(ds, stages), config, lo, hi), config


def assert_same(a, b, tol):
    assert np.abs(a.w_in.numpy() - b.w_in.numpy()).max() < tol
    assert np.abs(a.w_out.numpy() - b.w_out.numpy()).max() < tol
    assert np.array_equal(a.epochs, b.epochs) and np.array_equal(a.converged, b.converged)
    np.testing.assert_allclose(a.mse_end, b.mse_end, rtol=1e-9)
    np.testing.assert_allclose(a.curve, b.curve, rtol=1e-9)


@pytest.mark.parametrize("preset, stages, classic", [("paper", (1, 3), False), ("default", (1, 3), False),
                                                      ("default", (2,), True), ("paper", (2, 3), True)])
def test_fused_equals_torch_trainer(data_path, preset, stages, classic):
    pats, config = patterns_for(data_path, preset, stages, classic_jordan=classic)
    w_in, w_out = init_weights(range(4), config.hidden, 0.5, torch.float64)
    # A threshold some of the four networks reach within 25 epochs: per-network stopping is compared too.
    free = trainer.train_stage(w_in, w_out, pats, config, max_epochs=25, engine="torch", mse_threshold=-1.0)
    threshold = np.sort(free.mse_end)[1] * 1.0001
    runs = [trainer.train_stage(w_in, w_out, pats, config, max_epochs=25, engine=e, mse_threshold=threshold,
                                motor_threshold=-1.0) for e in ("fused", "torch")]
    assert 1 <= runs[0].converged.sum() < 4
    assert np.abs(runs[0].w_in.numpy() - w_in.numpy()).max() > 1e-3      # it trained
    assert_same(*runs, tol=1e-10)


def test_fused_float32_tracks_float64(data_path):
    pats, config = patterns_for(data_path, "default", (2, 3))
    w_in, w_out = init_weights(range(3), config.hidden, config.init_range, torch.float64)
    r64 = trainer.train_stage(w_in, w_out, pats, config, max_epochs=200, engine="fused")
    pats32 = replace(pats, static=pats.static.float(), joints=pats.joints.float(), targets=pats.targets.float(),
                     mask=pats.mask.float())
    r32 = trainer.train_stage(w_in.float(), w_out.float(), pats32, config, max_epochs=200, engine="fused")
    np.testing.assert_allclose(r32.mse_end, r64.mse_end, rtol=1e-3)


def test_classic_jordan_matches_the_reference(data_path):
    pats, config = patterns_for(data_path, "paper", (2,), classic_jordan=True)
    w_in, w_out = init_weights([3], config.hidden, config.init_range, torch.float64)
    res = trainer.train_stage(w_in, w_out, pats, config, max_epochs=25, engine="fused")
    net, _ = reference.train_one_seed(3, pats, config, 25)
    assert (res.w_in[0] - net.w_in.detach()).abs().max().item() < 1e-9
    full = trainer.train_stage(w_in, w_out, pats, replace(config, classic_jordan=False), max_epochs=25)
    assert (res.w_in - full.w_in).abs().max().item() > 1e-6      # the switch changes the gradient


def test_one_batch_trains_groups_and_grids_as_separate_calls_would(data_path):
    """Two pattern sets (a fold each) and a learning-rate x momentum grid in one call."""
    ds = data.load_dataset(data_path)
    config = replace(get_preset("paper", data_path=str(data_path)), dtype="float64")
    lo, hi = data.normalisation_limits(ds, config)
    seqs = data.stage_sequences(ds, (2,))
    folds = [build_patterns(ds, seqs[:-1], config, lo, hi), build_patterns(ds, seqs[1:], config, lo, hi)]
    w_in, w_out = init_weights(range(4), config.hidden, config.init_range, torch.float64)
    lr, mom, group = np.array([0.05, 0.2, 0.05, 0.2]), np.array([0.9, 0.5, 0.5, 0.9]), np.array([0, 0, 1, 1])
    batch = trainer.train_networks(w_in, w_out, folds, group, config, max_epochs=30, learning_rate=lr, momentum=mom)
    for k in range(4):
        alone = trainer.train_stage(w_in[k:k + 1], w_out[k:k + 1], folds[group[k]], config, max_epochs=30,
                                    learning_rate=lr[k], momentum=mom[k], engine="torch")
        assert (batch.w_in[k] - alone.w_in[0]).abs().max().item() < 1e-10, k
    torch_batch = trainer.train_networks(w_in, w_out, folds, group, config, max_epochs=30, learning_rate=lr,
                                         momentum=mom, engine="torch")
    assert (batch.w_out - torch_batch.w_out).abs().max().item() < 1e-10


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device here: the GPU path is not tested")
def test_cuda_equals_cpu(data_path):
    pats, config = patterns_for(data_path, "default", (2, 3))
    w_in, w_out = init_weights(range(3), config.hidden, config.init_range, torch.float64)
    cpu = trainer.train_stage(w_in, w_out, pats, config, max_epochs=30, engine="torch")
    gpu = trainer.train_stage(w_in, w_out, pats, replace(config, device="cuda"), max_epochs=30)
    assert (cpu.w_in - gpu.w_in).abs().max().item() < 1e-9
    np.testing.assert_allclose(cpu.mse_end, gpu.mse_end, rtol=1e-9)
