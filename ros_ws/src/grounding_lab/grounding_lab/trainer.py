"""Algorithm 5.1 for S seeds at once: batch BP with momentum, per-seed stopping by masking."""
import ctypes
import ctypes.util
from dataclasses import dataclass

import numpy as np
import torch

from . import bptt
from .data import OUT_JOINTS, STEPS, build_patterns, stage_sequences
from .seed import generator, init_weights


@dataclass
class StageResult:
    w_in: torch.Tensor
    w_out: torch.Tensor
    epochs: np.ndarray       # (S,) weight updates made before stopping
    converged: np.ndarray    # (S,) bool: the stopping criterion was met
    mse_start: np.ndarray    # (S,) MSE over the trained outputs at epoch 0
    mse_end: np.ndarray
    motor_mse_end: np.ndarray
    curve: np.ndarray        # (K, S) MSE every `curve_every` epochs


class Adam:
    """Adam moments for both weight tensors; step() returns the weight change."""

    def __init__(self, w_in, w_out):
        self.m = [torch.zeros_like(w_in), torch.zeros_like(w_out)]
        self.v = [torch.zeros_like(w_in), torch.zeros_like(w_out)]

    def step(self, k, g_in, g_out, config, keep):
        b1, b2 = config.adam_betas
        deltas = []
        for m, v, g in zip(self.m, self.v, (g_in, g_out)):
            m.mul_(b1).add_(g, alpha=1 - b1)
            v.mul_(b2).addcmul_(g, g, value=1 - b2)
            step = config.learning_rate * (m / (1 - b1 ** k)) / ((v / (1 - b2 ** k)).sqrt_().add_(1e-8))
            deltas.append(step.neg_().mul_(keep))
        return deltas


def stop_criterion(mse_all, mse_motor, config):
    done = mse_all <= config.mse_threshold
    if config.motor_mse_threshold is not None:
        done &= mse_motor <= config.motor_mse_threshold
    return done


def train_stage(w_in, w_out, patterns, config, noise_gen=None, progress=None, max_epochs=None,
                curve_every=10):
    """Train from (w_in, w_out) until every seed meets the criterion or max_epochs updates."""
    max_epochs = config.max_epochs if max_epochs is None else max_epochs
    w_in, w_out = w_in.clone(), w_out.clone()
    S, N, dtype = w_in.shape[0], patterns.static.shape[0], w_in.dtype
    v_in, v_out = torch.zeros_like(w_in), torch.zeros_like(w_out)
    adam = Adam(w_in, w_out)
    targets, mask = bptt.targets_over_time(patterns), bptt.mask_over_time(patterns)
    active = torch.ones(S, dtype=torch.bool)
    epochs = np.full(S, max_epochs)
    converged = np.zeros(S, dtype=bool)
    curve, mse_start = [], None
    for epoch in range(max_epochs + 1):
        noise = None
        if config.proprio_noise > 0:
            noise = torch.randn(STEPS, S, N, 7, generator=noise_gen, dtype=dtype) * config.proprio_noise
        rollout = bptt.forward(w_in, w_out, patterns.static, patterns.joints, config.closed_loop_training, noise)
        diff = bptt.output_error(rollout, targets, mask)
        _, mse_all, mse_motor = bptt.errors(diff, mask)
        if mse_start is None:
            mse_start = mse_all.numpy().copy()
        if epoch % curve_every == 0:
            curve.append(mse_all.numpy().copy())
        newly = stop_criterion(mse_all, mse_motor, config) & active
        if newly.any():
            idx = newly.nonzero().flatten().numpy()
            epochs[idx], converged[idx] = epoch, True
            active &= ~newly
        if epoch == max_epochs or not active.any():
            break
        if config.motor_loss_weight != 1.0:
            diff[..., OUT_JOINTS] *= config.motor_loss_weight
        g_in, g_out = bptt.backward(w_in, w_out, patterns.static, rollout, diff)
        keep = active.to(dtype)[:, None, None]      # frozen seeds stop moving
        if config.optimizer == "momentum":
            v_in.mul_(config.momentum).sub_(config.learning_rate * g_in).mul_(keep)
            v_out.mul_(config.momentum).sub_(config.learning_rate * g_out).mul_(keep)
        else:
            v_in, v_out = adam.step(epoch + 1, g_in, g_out, config, keep)
        w_in += v_in
        w_out += v_out
        if progress is not None:
            progress(1, int(active.sum()))
    return StageResult(w_in, w_out, epochs, converged, mse_start, mse_all.numpy().copy(),
                       mse_motor.numpy().copy(), np.array(curve))


def seed_list(config):
    return list(range(config.first_seed, config.first_seed + config.seeds))


def keep_freed_memory():
    """Ask glibc to reuse freed blocks instead of returning them to the system.

    Every epoch allocates the same few megabyte-sized tensors; above glibc's mmap threshold
    each one is a fresh mapping whose pages fault in on first touch, which cost about a
    third of an epoch. Elsewhere than glibc this does nothing.
    """
    M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6')
        libc.mallopt(M_MMAP_THRESHOLD, 256 << 20)
        libc.mallopt(M_TRIM_THRESHOLD, 512 << 20)
    except (OSError, AttributeError):
        pass


def train_all_stages(dataset, config, lower, upper, progress=None, max_epochs=None):
    """Stages I, II, III in turn, each starting from the previous stage's weights."""
    keep_freed_memory()
    torch.set_num_threads(config.num_threads)
    torch.set_flush_denormal(True)   # saturated logistic units make denormals, 100x slower
    dtype = getattr(torch, config.dtype)
    w_in, w_out = init_weights(seed_list(config), config.hidden, config.init_range, dtype)
    noise_gen = generator(10_000_019 + config.first_seed)
    results = []
    for stage, stages in enumerate(config.stage_sets, start=1):
        patterns = build_patterns(dataset, stage_sequences(dataset, stages), config, lower, upper)
        step = (lambda n, a, s=stage: progress(s, n, a)) if progress else None
        r = train_stage(w_in, w_out, patterns, config, noise_gen, step, max_epochs)
        results.append(r)
        w_in, w_out = r.w_in, r.w_out
    return results
