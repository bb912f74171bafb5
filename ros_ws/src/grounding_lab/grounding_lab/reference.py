"""A plain one-seed trainer with autograd: the specification the vectorised trainer must match.

Slow on purpose: one seed, a Python loop over time, torch autograd for the gradient.
"""
import torch

from .data import IN_STATE, OUT_JOINTS, STEPS
from .model import JordanNet
from .seed import init_weights


def sequence_loss(net, patterns, config):
    """(weighted loss E used for the gradient, MSE over trained outputs, motor MSE)."""
    N = patterns.static.shape[0]
    weight = torch.ones(49, dtype=net.w_in.dtype)
    weight[OUT_JOINTS] = config.motor_loss_weight
    state = torch.full((N, 7), 0.5, dtype=net.w_in.dtype)
    joints = patterns.joints[:, 0]
    loss = sq_all = sq_motor = 0.0
    for t in range(STEPS):
        x = patterns.static[:, :-1].clone()
        x[:, 14:21] = joints
        x[:, IN_STATE] = state
        y, _ = net(x)
        target = patterns.targets.clone()
        target[:, OUT_JOINTS] = patterns.joints[:, t + 1]
        sq = (y - target) ** 2 * patterns.mask
        loss = loss + 0.5 * (sq * weight).sum() / N
        sq_all = sq_all + sq.sum()
        sq_motor = sq_motor + sq[:, OUT_JOINTS].sum()
        state = y[:, OUT_JOINTS]
        joints = state if config.closed_loop_training else patterns.joints[:, t + 1]
    mse_all = sq_all / (STEPS * patterns.mask.sum())
    mse_motor = sq_motor / (STEPS * patterns.mask[:, OUT_JOINTS].sum())
    return loss, mse_all, mse_motor


def train_one_seed(seed, patterns, config, max_epochs):
    """Same algorithm as trainer.train_stage for a single seed (no proprioceptive noise)."""
    w_in, w_out = init_weights([seed], config.hidden, config.init_range, torch.float64)
    net = JordanNet(w_in[0], w_out[0])
    params = [net.w_in, net.w_out]
    velocity = [torch.zeros_like(p) for p in params]
    m = [torch.zeros_like(p) for p in params]
    v = [torch.zeros_like(p) for p in params]
    for epoch in range(max_epochs + 1):
        loss, mse_all, mse_motor = sequence_loss(net, patterns, config)
        done = mse_all <= config.mse_threshold
        if config.motor_mse_threshold is not None:
            done = done and mse_motor <= config.motor_mse_threshold
        if done or epoch == max_epochs:
            return net, epoch
        grads = torch.autograd.grad(loss, params)
        with torch.no_grad():
            for i, (p, g) in enumerate(zip(params, grads)):
                if config.optimizer == "momentum":
                    velocity[i] = config.momentum * velocity[i] - config.learning_rate * g
                    p += velocity[i]
                else:
                    b1, b2 = config.adam_betas
                    k = epoch + 1
                    m[i] = b1 * m[i] + (1 - b1) * g
                    v[i] = b2 * v[i] + (1 - b2) * g * g
                    p -= config.learning_rate * (m[i] / (1 - b1 ** k)) / ((v[i] / (1 - b2 ** k)).sqrt() + 1e-8)
