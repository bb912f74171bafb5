"""A plain one-seed trainer: the specification the fast trainers must match.

Slow on purpose and independent of them: model.rollout for the forward, torch autograd for
the gradient, torch.optim for the update (the fast trainers write theirs by hand, so a
mistake in either formula shows as a mismatch in tests/grounding_lab/test_bptt.py).
"""
import torch

from . import model
from .data import STEPS, default_layout
from .model import JordanNet
from .seed import init_weights


def sequence_loss(net, patterns, config):
    """(weighted loss E used for the gradient, MSE over trained outputs, motor MSE)."""
    N = patterns.static.shape[0]
    layout = patterns.layout or default_layout()
    OUT_JOINTS = layout.out_joints
    weight = torch.ones(layout.n_out, dtype=net.w_in.dtype)
    weight[OUT_JOINTS] = config.motor_loss_weight
    y, _ = model.rollout(net.w_in[None], net.w_out[None], patterns.static, patterns.joints,
                         config.closed_loop_training, classic=config.classic_jordan, layout=layout)
    target = patterns.targets.expand(STEPS, N, layout.n_out).clone()
    target[..., OUT_JOINTS] = patterns.joints[:, 1:STEPS + 1].transpose(0, 1)
    sq = (y[:, 0] - target) ** 2 * patterns.mask
    loss = 0.5 * (sq * weight).sum() / N
    mse_all = sq.sum() / (STEPS * patterns.mask.sum())
    mse_motor = sq[..., OUT_JOINTS].sum() / (STEPS * patterns.mask[:, OUT_JOINTS].sum())
    return loss, mse_all, mse_motor


def optimiser(params, config):
    if config.optimizer == "momentum":
        return torch.optim.SGD(params, lr=config.learning_rate, momentum=config.momentum)
    return torch.optim.Adam(params, lr=config.learning_rate, betas=config.adam_betas, eps=1e-8)


def train_one_seed(seed, patterns, config, max_epochs):
    """Same algorithm as trainer.train_stage for a single seed (no proprioceptive noise)."""
    layout = patterns.layout or default_layout()
    w_in, w_out = init_weights([seed], config.hidden, config.init_range, torch.float64, layout.n_in, layout.n_out)
    net = JordanNet(w_in[0], w_out[0], layout)
    opt = optimiser(net.parameters(), config)
    for epoch in range(max_epochs + 1):
        loss, mse_all, mse_motor = sequence_loss(net, patterns, config)
        done = mse_all <= config.mse_threshold
        if config.motor_mse_threshold is not None:
            done = done and mse_motor <= config.motor_mse_threshold
        if done or epoch == max_epochs:
            return net, epoch
        opt.zero_grad()
        loss.backward()
        opt.step()
