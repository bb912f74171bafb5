"""Algorithm 5.1 for a batch of networks at once: batch BP with momentum (or Adam), per-network
stopping by freezing.

A batch is seeds x folds x settings: `train_networks` takes one pattern set per group of
networks (a fold, a shuffled-label null, ...) and per-network learning rates, momenta and
thresholds (a grid), and trains them all in one call. `train_stage` is the one-group case.

Two engines compute the same thing (tests/grounding_lab/test_fused.py, test_bptt.py):
  "fused": fused.cpp, the CPU default (docs/network.md: the measured speed against the rest);
  "torch": bptt.py's batched forward and hand-written gradient, for proprioceptive noise
           (its random stream is torch's) and for --device cuda.
The update is written by hand, not torch.optim: it must freeze converged networks and take a
learning rate and momentum per network, and in the fused engine it runs inside the kernel;
reference.py checks it against torch.optim.
"""
import ctypes
import ctypes.util
from dataclasses import dataclass

import numpy as np
import torch

from . import bptt, fused
from .data import STEPS, Layout, stage_sequences
from .patterns import build_patterns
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
    """Adam moments for both weight tensors; step() returns the weight change. lr: a number or
    a per-network (S, 1, 1) tensor."""

    def __init__(self, w_in, w_out):
        self.m = [torch.zeros_like(w_in), torch.zeros_like(w_out)]
        self.v = [torch.zeros_like(w_in), torch.zeros_like(w_out)]

    def step(self, k, g_in, g_out, config, keep, lr):
        b1, b2 = config.adam_betas
        deltas = []
        for m, v, g in zip(self.m, self.v, (g_in, g_out)):
            m.mul_(b1).add_(g, alpha=1 - b1)
            v.mul_(b2).addcmul_(g, g, value=1 - b2)
            step = lr * (m / (1 - b1 ** k)) / ((v / (1 - b2 ** k)).sqrt_().add_(1e-8))
            deltas.append(step.neg_().mul_(keep))
        return deltas


def stop_criterion(mse_all, mse_motor, mse_threshold, motor_threshold):
    done = mse_all <= mse_threshold
    return done & ((motor_threshold < 0) | (mse_motor <= motor_threshold))


def _per_network(value, default, S):
    return np.broadcast_to(np.asarray(default if value is None else value, dtype=float), (S,)).copy()


def choose_engine(config, engine=None):
    if engine is not None:
        return engine
    if config.device != "cpu" or config.proprio_noise > 0 or not fused.available():
        return "torch"
    return "fused"


def train_stage(w_in, w_out, patterns, config, noise_gen=None, progress=None, max_epochs=None,
                curve_every=10, **per_network):
    """Train from (w_in, w_out) until every network meets the criterion or max_epochs updates.
    per_network: learning_rate, momentum, mse_threshold, motor_threshold, engine (see train_networks)."""
    return train_networks(w_in, w_out, [patterns], None, config, noise_gen, progress, max_epochs, curve_every,
                          **per_network)


def train_networks(w_in, w_out, groups, group_of, config, noise_gen=None, progress=None, max_epochs=None,
                   curve_every=10, learning_rate=None, momentum=None, mse_threshold=None, motor_threshold=None,
                   engine=None, mse_progress=None):
    """Train S networks, network k on the patterns groups[group_of[k]] (group_of None: all on
    groups[0]). learning_rate, momentum, mse_threshold, motor_threshold: None (the config's),
    a number or an (S,) array; motor_threshold < 0 means none. progress(epochs, active);
    mse_progress(mse): each network's latest error, where progress is called (fused engine)."""
    S = w_in.shape[0]
    group_of = np.zeros(S, int) if group_of is None else np.asarray(group_of, int)
    if group_of.shape != (S,) or group_of.min() < 0 or group_of.max() >= len(groups):
        raise ValueError(f"group_of needs one group index in 0..{len(groups) - 1} per network ({S})")
    max_epochs = config.max_epochs if max_epochs is None else max_epochs
    motor_default = -1.0 if config.motor_mse_threshold is None else config.motor_mse_threshold
    hyper = dict(learning_rate=_per_network(learning_rate, config.learning_rate, S),
                 momentum=_per_network(momentum, config.momentum, S),
                 mse_threshold=_per_network(mse_threshold, config.mse_threshold, S),
                 motor_threshold=_per_network(motor_threshold, motor_default, S))
    if choose_engine(config, engine) == "fused":
        return _train_fused(w_in, w_out, groups, group_of, config, progress, max_epochs, curve_every, hyper,
                            mse_progress)
    if len(groups) == 1:
        return _train_torch(w_in, w_out, groups[0], config, noise_gen, progress, max_epochs, curve_every, hyper)
    parts = {}      # the torch engine trains one group at a time
    for g in range(len(groups)):
        idx = np.flatnonzero(group_of == g)
        if len(idx):
            parts[g] = (idx, _train_torch(w_in[idx], w_out[idx], groups[g], config, noise_gen, progress,
                                          max_epochs, curve_every, {k: v[idx] for k, v in hyper.items()}))
    return _merge(parts, S)


def _merge(parts, S):
    first = next(iter(parts.values()))[1]
    rows = max(r.curve.shape[0] for _, r in parts.values())
    w_in = torch.empty((S,) + tuple(first.w_in.shape[1:]), dtype=first.w_in.dtype)
    w_out = torch.empty((S,) + tuple(first.w_out.shape[1:]), dtype=first.w_out.dtype)
    out = {k: np.empty(S, dtype=getattr(first, k).dtype) for k in
           ("epochs", "converged", "mse_start", "mse_end", "motor_mse_end")}
    curve = np.empty((rows, S), dtype=first.curve.dtype)
    for idx, r in parts.values():
        w_in[idx], w_out[idx] = r.w_in.cpu(), r.w_out.cpu()
        for k in out:
            out[k][idx] = getattr(r, k)
        curve[:, idx] = np.vstack([r.curve, np.repeat(r.curve[-1:], rows - r.curve.shape[0], 0)])
    return StageResult(w_in, w_out, curve=curve, **out)


def _train_fused(w_in, w_out, groups, group_of, config, progress, max_epochs, curve_every, hyper,
                 mse_progress=None):
    dtype = w_in.dtype
    counts = [p.static.shape[0] for p in groups]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    cat = lambda name: torch.cat([getattr(p, name).to(dtype) for p in groups]).numpy()
    batch = fused.Batch(w_in.numpy(), w_out.numpy(), cat("static"), cat("joints"), cat("targets"), cat("mask"),
                        starts[group_of], np.asarray(counts)[group_of], config, layout=groups[0].layout,
                        max_epochs=max_epochs,
                        curve_every=curve_every, **hyper)
    chunk = 50 if progress is not None else max_epochs + 1
    while not batch.done:
        advanced = batch.run(chunk, config.num_threads)
        if mse_progress is not None:   # the curve's row of the last epoch run
            mse_progress(batch.curve[batch.last_epoch() // curve_every].copy())
        if progress is not None:
            progress(advanced, int(batch.active.sum()))
    rows = batch.last_epoch() // curve_every + 1
    return StageResult(torch.from_numpy(batch.w_in), torch.from_numpy(batch.w_out), batch.epochs.astype(int),
                       batch.converged.astype(bool), batch.mse_start.copy(), batch.mse_end.copy(),
                       batch.motor_end.copy(), batch.curve[:rows].copy())


def _train_torch(w_in, w_out, patterns, config, noise_gen, progress, max_epochs, curve_every, hyper):
    device = torch.device(config.device)
    dtype = w_in.dtype
    w_in, w_out = w_in.to(device, copy=True), w_out.to(device, copy=True)
    static, joints = patterns.static.to(device, dtype), patterns.joints.to(device, dtype)
    S, N = w_in.shape[0], static.shape[0]
    layout = patterns.layout
    col = lambda a: torch.as_tensor(a, dtype=dtype, device=device)[:, None, None]
    lr, momentum = col(hyper["learning_rate"]), col(hyper["momentum"])
    mse_threshold = torch.as_tensor(hyper["mse_threshold"], dtype=dtype, device=device)
    motor_threshold = torch.as_tensor(hyper["motor_threshold"], dtype=dtype, device=device)
    v_in, v_out = torch.zeros_like(w_in), torch.zeros_like(w_out)
    adam = Adam(w_in, w_out)
    targets = bptt.targets_over_time(patterns).to(device, dtype)
    mask = bptt.mask_over_time(patterns)
    mask = None if mask is None else mask.to(device, dtype)
    active = torch.ones(S, dtype=torch.bool, device=device)
    epochs = np.full(S, max_epochs)
    converged = np.zeros(S, dtype=bool)
    curve, mse_start = [], None
    for epoch in range(max_epochs + 1):
        noise = None
        if config.proprio_noise > 0:
            noise = torch.randn(STEPS, S, N, layout.n_joint, generator=noise_gen, dtype=dtype)
            noise = (noise * config.proprio_noise).to(device)
        rollout = bptt.forward(w_in, w_out, static, joints, config.closed_loop_training, noise, layout)
        diff = bptt.output_error(rollout, targets, mask)
        _, mse_all, mse_motor = bptt.errors(diff, mask, layout)
        if mse_start is None:
            mse_start = mse_all.cpu().numpy().copy()
        if epoch % curve_every == 0:
            curve.append(mse_all.cpu().numpy().copy())
        newly = stop_criterion(mse_all, mse_motor, mse_threshold, motor_threshold) & active
        if newly.any():
            idx = newly.nonzero().flatten().cpu().numpy()
            epochs[idx], converged[idx] = epoch, True
            active &= ~newly
        if epoch == max_epochs or not active.any():
            break
        if config.motor_loss_weight != 1.0:
            diff[..., layout.out_joints] *= config.motor_loss_weight
        g_in, g_out = bptt.backward(w_in, w_out, static, rollout, diff, classic=config.classic_jordan)
        keep = active.to(dtype)[:, None, None]      # frozen networks stop moving
        if config.optimizer == "momentum":
            v_in.mul_(momentum).sub_(lr * g_in).mul_(keep)
            v_out.mul_(momentum).sub_(lr * g_out).mul_(keep)
        else:
            v_in, v_out = adam.step(epoch + 1, g_in, g_out, config, keep, lr)
        w_in += v_in
        w_out += v_out
        if progress is not None:
            progress(1, int(active.sum()))
    return StageResult(w_in.cpu(), w_out.cpu(), epochs, converged, mse_start, mse_all.cpu().numpy().copy(),
                       mse_motor.cpu().numpy().copy(), np.array(curve))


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


def train_all_stages(dataset, config, lower, upper, progress=None, max_epochs=None, engine=None):
    """Stages I, II, III in turn, each starting from the previous stage's weights."""
    keep_freed_memory()
    torch.set_num_threads(config.num_threads)
    torch.set_flush_denormal(True)   # saturated logistic units make denormals, 100x slower
    dtype = getattr(torch, config.dtype)
    layout = Layout.of(dataset)
    w_in, w_out = init_weights(seed_list(config), config.hidden, config.init_range, dtype, layout.n_in, layout.n_out)
    noise_gen = generator(10_000_019 + config.first_seed)
    results = []
    for stage, stages in enumerate(config.stage_sets, start=1):
        patterns = build_patterns(dataset, stage_sequences(dataset, stages), config, lower, upper)
        step = (lambda n, a, s=stage: progress(s, n, a)) if progress else None
        r = train_stage(w_in, w_out, patterns, config, noise_gen, step, max_epochs, engine=engine)
        results.append(r)
        w_in, w_out = r.w_in, r.w_out
    return results
