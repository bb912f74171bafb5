"""Batched training of any model family with torch autograd: S networks, each on its own pattern
set (seeds x folds x nulls in one call), the stopping rule and update of trainer.py.

The loss, the stopping rule and the update are Algorithm 5.1's as trainer.py states them for
the Jordan net: E = 1/2 sum over steps, outputs and sequences of mask x (y - d)^2 divided by
the network's number of sequences (the motor outputs' error weighted by
Config.motor_loss_weight); a network stops when the MSE over its outputs that carry an error
is <= Config.mse_threshold and (if set) the motor MSE <= Config.motor_mse_threshold, and is then
frozen while the others train; Adam (or momentum) with one update per epoch from the whole
batch gradient. Networks are independent, so the gradient of the summed loss is each one's own.
"""
import numpy as np
import torch

from ..data import STEPS
from ..trainer import stop_criterion


def pack(groups, group_of, dtype):
    """Per-network tensors from pattern groups: network k gets groups[group_of[k]]; shorter sets
    are padded with rows whose mask is 0. -> static (S, N, n_in+1), joints (S, N, 13, J),
    targets (S, N, n_out), mask (S, N, n_out), count (S,)."""
    n_max = max(p.static.shape[0] for p in groups)

    def pad(t):
        extra = n_max - t.shape[0]
        return torch.cat([t, t[:1].expand(extra, *t.shape[1:]) * 0 + t[:1]]) if extra else t

    parts = {k: torch.stack([pad(getattr(p, k).to(dtype)) for p in groups]) for k in ("static", "joints", "targets")}
    masks = []
    for p in groups:
        m = p.mask.to(dtype)
        extra = n_max - m.shape[0]
        masks.append(torch.cat([m, torch.zeros(extra, m.shape[1], dtype=dtype)]) if extra else m)
    g = torch.as_tensor(np.asarray(group_of), dtype=torch.long)
    count = torch.tensor([p.static.shape[0] for p in groups], dtype=dtype)[g]
    return parts["static"][g], parts["joints"][g], parts["targets"][g], torch.stack(masks)[g], count


def over_time(targets, joints, mask, layout):
    """(T, S, N, n_out) targets (joint row t+1 at step t) and mask."""
    d = targets[None].repeat(STEPS, 1, 1, 1)
    d[..., layout.out_joints] = joints[:, :, 1:STEPS + 1].permute(2, 0, 1, 3)
    return d, mask[None].expand(STEPS, *mask.shape)


def train(rollout, params, trainable, static, joints, targets, mask, count, config, closed_loop, layout,
          max_epochs=None, extra_loss=None, curve_every=10, learning_rate=None):
    """Train params[trainable] of S networks until each meets the stopping rule or max_epochs.
    rollout(params, static, joints, closed_loop) -> (outputs (T,S,N,n_out), hidden). extra_loss(params)
    -> (S,) added to the loss (not to the stopping MSE). Returns (params, record dict)."""
    max_epochs = config.max_epochs if max_epochs is None else max_epochs
    S = static.shape[0]
    dtype = static.dtype
    params = {k: v.detach().clone().to(dtype) for k, v in params.items()}
    for k in trainable:
        params[k].requires_grad_(True)
    d, m = over_time(targets, joints, mask, layout)
    n_err = m.sum((0, 2, 3)).clamp_min(1.0)
    mj = m[..., layout.out_joints]
    n_motor = mj.sum((0, 2, 3)).clamp_min(1.0)
    weight = torch.ones(m.shape[-1], dtype=dtype)
    weight[layout.out_joints] = config.motor_loss_weight
    mse_thr = config.mse_threshold
    motor_thr = -1.0 if config.motor_mse_threshold is None else config.motor_mse_threshold
    lr = config.learning_rate if learning_rate is None else learning_rate
    state = {k: (torch.zeros_like(params[k]), torch.zeros_like(params[k])) for k in trainable}
    active = torch.ones(S, dtype=torch.bool)
    epochs = np.full(S, max_epochs)
    converged = np.zeros(S, bool)
    curve, mse_start = [], None
    b1, b2 = config.adam_betas
    for epoch in range(max_epochs + 1):
        y, _ = rollout(params, static, joints, closed_loop)
        diff = (y - d) * m
        sq = diff.detach() ** 2
        mse_all = sq.sum((0, 2, 3)) / n_err
        mse_motor = sq[..., layout.out_joints].sum((0, 2, 3)) / n_motor
        if mse_start is None:
            mse_start = mse_all.numpy().copy()
        if epoch % curve_every == 0:
            curve.append(mse_all.numpy().copy())
        newly = stop_criterion(mse_all.numpy(), mse_motor.numpy(), mse_thr, motor_thr) & active.numpy()
        if newly.any():
            epochs[newly], converged[newly] = epoch, True
            active &= ~torch.from_numpy(newly)
        if epoch == max_epochs or not active.any() or not trainable:
            if not trainable:
                epochs[:] = 0
            break
        loss = 0.5 * ((diff ** 2) * weight).sum((0, 2, 3)) / count
        if extra_loss is not None:
            loss = loss + extra_loss(params)
        grads = torch.autograd.grad(loss.sum(), [params[k] for k in trainable], allow_unused=True)
        keep = active.to(dtype)
        with torch.no_grad():
            for k, g in zip(trainable, grads):
                if g is None:
                    continue
                kk = keep.view(S, *([1] * (g.dim() - 1)))
                mo, v = state[k]
                if config.optimizer == "adam":
                    mo.mul_(b1).add_(g, alpha=1 - b1)
                    v.mul_(b2).addcmul_(g, g, value=1 - b2)
                    t = epoch + 1
                    step = lr * (mo / (1 - b1 ** t)) / ((v / (1 - b2 ** t)).sqrt() + 1e-8)
                    params[k] -= step * kk
                else:
                    mo.mul_(config.momentum).sub_(lr * g).mul_(kk)
                    params[k] += mo
    params = {k: v.detach() for k, v in params.items()}
    return params, {"epochs": epochs, "converged": converged, "mse_start": mse_start,
                    "mse_end": mse_all.numpy().copy(), "motor_mse_end": mse_motor.numpy().copy(),
                    "curve": np.array(curve)}
