"""The hand-written BPTT against finite differences and against model.rollout, and both batched
trainers (torch and fused) against the plain one-seed autograd + torch.optim reference."""
from dataclasses import replace

import pytest
import torch

from grounding_lab import bptt, data, fused, model, reference, trainer
from grounding_lab.config import get_preset
from grounding_lab.model import JordanNet
from grounding_lab.patterns import build_patterns
from grounding_lab.seed import init_weights


def patterns_for(data_path, preset, stages, **kw):
    config = replace(get_preset(preset, data_path=str(data_path)), dtype="float64", **kw)
    ds = data.load_dataset(config.data_path)
    lo, hi = data.normalisation_limits(ds, config)
    return build_patterns(ds, data.stage_sequences(ds, stages), config, lo, hi), config


@pytest.mark.parametrize("closed_loop", [False, True])
def test_gradient_matches_finite_differences(data_path, closed_loop):
    # Stages I + III: a mask that silences word outputs for some sequences, and USE/MAKE inputs.
    pats, _ = patterns_for(data_path, "default", (1, 3))
    w_in, w_out = init_weights([3, 4], 13, 1.0, torch.float64)     # big weights: non-trivial slopes
    noise = torch.randn(12, 2, pats.static.shape[0], 7, dtype=torch.float64,
                        generator=torch.Generator().manual_seed(0)) * 0.05
    targets, mask = bptt.targets_over_time(pats), bptt.mask_over_time(pats)
    assert mask is not None

    def loss(wi, wo):
        r = bptt.forward(wi, wo, pats.static, pats.joints, closed_loop, noise)
        return bptt.errors(bptt.output_error(r, targets, mask), mask)[0].sum().item()

    r = bptt.forward(w_in, w_out, pats.static, pats.joints, closed_loop, noise)
    g_in, g_out = bptt.backward(w_in, w_out, pats.static, r, bptt.output_error(r, targets, mask))
    eps = 1e-6
    # Every input group (action word, joints, object word, feature, state, bias) and output group.
    in_points = [(0, 0, 0), (1, 15, 3), (0, 25, 7), (1, 40, 12), (0, 52, 5), (1, 56, 2)]
    out_points = [(0, 0, 0), (1, 3, 20), (0, 7, 28), (1, 12, 45), (0, 13, 30)]
    for w, g, idx in [(w_in, g_in, i) for i in in_points] + [(w_out, g_out, i) for i in out_points]:
        wp, wm = w.clone(), w.clone()
        wp[idx] += eps
        wm[idx] -= eps
        args_p = (wp, w_out) if w is w_in else (w_in, wp)
        args_m = (wm, w_out) if w is w_in else (w_in, wm)
        numeric = (loss(*args_p) - loss(*args_m)) / (2 * eps)
        # abs 3e-8: the round-off of the difference quotient
        assert g[idx].item() == pytest.approx(numeric, rel=1e-5, abs=3e-8), idx


@pytest.mark.parametrize("engine", ["torch", "fused"])
@pytest.mark.parametrize("preset", ["paper", "default"])
def test_vectorised_trainer_matches_one_seed_trainer(data_path, preset, engine):
    if engine == "fused" and not fused.available():
        pytest.skip("no C++ compiler: the fused trainer cannot be built")
    pats, config = patterns_for(data_path, preset, (2, 3))
    epochs = 25
    w_in, w_out = init_weights([7, 8, 9], config.hidden, config.init_range, torch.float64)
    res = trainer.train_stage(w_in, w_out, pats, config, max_epochs=epochs, engine=engine)
    net, _ = reference.train_one_seed(8, pats, config, epochs)
    moved = (res.w_in[1] - w_in[1]).abs().max().item()
    assert moved > 1e-3                                       # training did change the weights
    assert (res.w_in[1] - net.w_in.detach()).abs().max().item() < 1e-6
    assert (res.w_out[1] - net.w_out.detach()).abs().max().item() < 1e-6


@pytest.mark.parametrize("closed_loop", [False, True])
def test_bptt_forward_is_the_model(data_path, closed_loop):
    pats, _ = patterns_for(data_path, "default", (1, 3))
    w_in, w_out = init_weights([1, 2], 13, 1.0, torch.float64)
    noise = torch.randn(12, 2, pats.static.shape[0], 7, dtype=torch.float64,
                        generator=torch.Generator().manual_seed(0)) * 0.05
    r = bptt.forward(w_in, w_out, pats.static, pats.joints, closed_loop, noise)
    y, h = model.rollout(w_in, w_out, pats.static, pats.joints, closed_loop, noise)
    assert torch.allclose(r.hidden, h, atol=1e-13, rtol=0)
    assert torch.allclose(r.outputs, y.permute(1, 0, 2, 3).reshape(r.outputs.shape), atol=1e-13, rtol=0)


def test_stepping_net_reproduces_batched_rollout(data_path):
    pats, _ = patterns_for(data_path, "default", (2,))
    w_in, w_out = init_weights([1], 13, 1.0, torch.float64)
    r = bptt.forward(w_in, w_out, pats.static, pats.joints, True)
    net = JordanNet(w_in[0], w_out[0])
    n = 4
    s = pats.static[n]
    outs, hids = net.rollout(s[data.IN_ACTION], s[data.IN_OBJECT], s[data.IN_FEATURES], pats.joints[n, 0])
    batched = r.outputs[0].view(12, -1, 49)[:, n]
    assert torch.allclose(outs, batched, atol=1e-12)
    assert torch.allclose(hids, r.hidden[:, 0, n], atol=1e-12)


def test_frozen_seed_stops_moving(data_path):
    """Per-seed stopping: a seed that meets the criterion keeps its weights while others train."""
    pats, config = patterns_for(data_path, "paper", (2,))
    w_in, w_out = init_weights([0, 1], 13, 0.1, torch.float64)
    config = replace(config, mse_threshold=1.0)              # met at epoch 0 by every seed
    res = trainer.train_stage(w_in, w_out, pats, config, max_epochs=50)
    assert res.converged.all() and (res.epochs == 0).all()
    assert torch.equal(res.w_in, w_in)
