"""Forward pass and hand-written back-propagation through time for S seeds at once.

Weights carry a leading seed dimension: W_in (S, n_in+1, H) maps input+bias to hidden,
W_out (S, H+1, n_out) maps hidden+bias to the outputs (sizes and slices: data.Layout). Every tensor below is time-major,
(T, S, N, ...), so that a time slice is contiguous. Autograd would record ~100 tiny ops
per step; writing the gradient out keeps the step to a handful of batched matmuls
(scripts/bench_train.sh measures it against autograd on model.rollout, docs/network.md).
This forward is model.rollout's arithmetic, restated to keep what the backward needs
(tests/grounding_lab/test_bptt.py holds the two equal).

The loss is E = 0.5 * sum(mask * (y - d)^2) / N over time steps, outputs and the N
sequences (one seed's E does not depend on another seed's weights, so the gradient of the
sum over seeds is every seed's own gradient). The gradient is exact, through the state
units (and, in closed loop, through the fed-back joints) over all 12 steps; with
classic=True (Config.classic_jordan) the fed-back units count as plain inputs.
"""
from dataclasses import dataclass

import torch

from .data import STEPS, Layout, default_layout


@dataclass
class Rollout:
    hidden: torch.Tensor    # (T, S, N, H)
    outputs: torch.Tensor   # (S, T*N, n_out): seed-major, so the big matmuls are one bmm per seed
    hidden_by_seed: torch.Tensor  # (S, T*N, H)
    joints_in: torch.Tensor  # (T, S, N, 7) proprioception the net read
    state: torch.Tensor     # (T+1, S, N, 7) state units; state[t+1] = motor output at t
    closed_loop: bool
    layout: Layout = None


def forward(W_in, W_out, static, joint_rows, closed_loop, noise=None, layout=None):
    """Run N sequences for STEPS steps. joint_rows (N, 13, J): the recorded normalised joints
    (teacher forcing reads rows 0..11; closed loop reads only row 0, then its own output).
    noise (T, S, N, J) or None is added to the proprioceptive input. layout: the dataset's
    (patterns.layout; default: the default lexicon's)."""
    layout = layout or default_layout()
    layout.check_weights(W_in.shape, W_out.shape)
    S, H = W_in.shape[0], W_in.shape[2]
    N, T, J = static.shape[0], STEPS, layout.n_joint
    dtype = W_in.dtype
    w_joint, w_state = W_in[:, layout.in_joints], W_in[:, layout.in_state]
    w_motor, b_motor = W_out[:, :H, layout.out_joints], W_out[:, H:, layout.out_joints]
    rows = joint_rows.transpose(0, 1)[:T]                      # (T, N, J)
    fixed_joints = torch.zeros(T, S, N, J, dtype=dtype, device=W_in.device)   # the part not fed back
    if closed_loop:
        fixed_joints[0] = rows[0]
    else:
        fixed_joints[:] = rows[:, None]
    if noise is not None:
        fixed_joints += noise
    # Everything that does not depend on the fed-back motor output, before the time loop.
    base_static = torch.matmul(static, W_in)                                  # (S, N, H)
    if closed_loop and noise is None:       # only step 0 reads recorded joints
        base = [base_static + torch.bmm(fixed_joints[0], w_joint)] + [base_static] * (T - 1)
    else:
        base = base_static + torch.matmul(fixed_joints, w_joint)              # (T, S, N, H)
    w_feedback = w_state + w_joint if closed_loop else w_state
    # baddbmm with a broadcast bias is several times slower than with a full-shaped one.
    b_motor = b_motor.expand(S, N, J).contiguous()
    hidden = torch.empty(T, S, N, H, dtype=dtype, device=W_in.device)
    state = torch.empty(T + 1, S, N, J, dtype=dtype, device=W_in.device)
    state[0] = 0.5
    # Step 0 reads state 0.5 through the state weights only (its joints are the recorded home).
    torch.sigmoid(torch.baddbmm(base[0], state[0], w_state), out=hidden[0])
    torch.sigmoid(torch.baddbmm(b_motor, hidden[0], w_motor), out=state[1])
    for t in range(1, T):
        torch.sigmoid(torch.baddbmm(base[t], state[t], w_feedback), out=hidden[t])
        torch.sigmoid(torch.baddbmm(b_motor, hidden[t], w_motor), out=state[t + 1])
    hidden_by_seed = hidden.transpose(0, 1).reshape(S, T * N, H)
    outputs = torch.baddbmm(W_out[:, H:], hidden_by_seed, W_out[:, :H]).sigmoid_()
    joints_in = fixed_joints
    if closed_loop:
        joints_in = fixed_joints.clone()
        joints_in[1:] += state[1:T]
    return Rollout(hidden, outputs, hidden_by_seed, joints_in, state, closed_loop, layout)


def targets_over_time(patterns):
    """(1, T*N, n_out) targets, time-major rows: the constant word/feature targets and joint
    row t+1 at step t."""
    T, N = STEPS, patterns.static.shape[0]
    d = patterns.targets[None].repeat(T, 1, 1)
    d[:, :, (patterns.layout or default_layout()).out_joints] = patterns.joints.transpose(0, 1)[1:T + 1]
    return d.reshape(1, T * N, -1)


def mask_over_time(patterns):
    """(1, T*N, n_out) mask, or None when every output of every sequence carries an error."""
    if bool((patterns.mask == 1).all()):
        return None
    return patterns.mask.repeat(STEPS, 1)[None]


def output_error(rollout, targets, mask):
    """(y - d), zero where the mask removes the error: (S, T*N, n_out)."""
    diff = rollout.outputs - targets
    if mask is not None:
        diff.mul_(mask)
    return diff


def errors(diff, mask, layout=None):
    """Per-seed (loss E, MSE over the trained outputs, MSE over the motor outputs)."""
    layout = layout or default_layout()
    OUT_JOINTS = layout.out_joints
    S, rows, width = diff.shape
    n_err = rows * width if mask is None else float(mask.sum())
    n_motor = rows * layout.n_joint if mask is None else float(mask[..., OUT_JOINTS].sum())
    flat = diff.view(S, 1, rows * width)
    per_seed = torch.bmm(flat, flat.transpose(1, 2)).view(S)   # sum of squares in one BLAS pass
    motor = diff[..., OUT_JOINTS]
    mse_motor = (motor * motor).sum((1, 2)) / max(n_motor, 1.0)
    return 0.5 * per_seed * STEPS / rows, per_seed / n_err, mse_motor


def backward(W_in, W_out, static, rollout, diff, classic=False):
    """Exact dE/dW_in, dE/dW_out for every seed (same shapes as the weights), from the
    masked output error diff = output_error(...). diff is overwritten. classic: no gradient
    through the fed-back units (the one-step gradient of Jordan's original training)."""
    S, H, T, N = W_in.shape[0], W_in.shape[2], STEPS, static.shape[0]
    layout = rollout.layout or default_layout()
    OUT_JOINTS, J = layout.out_joints, layout.n_joint
    y, h = rollout.outputs, rollout.hidden
    slope = torch.addcmul(y, y, y, value=-1.0)                 # y (1 - y), logistic derivative
    dz = diff.mul_(slope)                                      # (S, T*N, n_out); the 1/N comes last
    # Time-major, contiguous copies: the loop below reads one time slice per step, and
    # strided slices make each of its small ops several times slower.
    dh_local = torch.bmm(dz, W_out[:, :H].transpose(1, 2)).view(S, T, N, H).transpose(0, 1).contiguous()
    dz4 = dz.view(S, T, N, -1)
    motor_slope = slope.view(S, T, N, -1)[..., OUT_JOINTS].transpose(0, 1).contiguous()
    dz_feedback_all = torch.zeros(T, S, N, J, dtype=dz.dtype, device=dz.device)  # motor error fed back from t+1
    hidden_slope = h * (1.0 - h)
    w_motor_t = W_out[:, :H, OUT_JOINTS].transpose(1, 2)       # (S, J, H)
    w_state = W_in[:, layout.in_state]
    w_feedback_t = (w_state + W_in[:, layout.in_joints] if rollout.closed_loop else w_state).transpose(1, 2)
    da = torch.empty_like(h)
    grad_motor = None                                          # dE/d(motor output at t) from t+1
    for t in range(T - 1, -1, -1):
        if grad_motor is None:
            dh = dh_local[t]
        else:
            dz_feedback = torch.mul(grad_motor, motor_slope[t], out=dz_feedback_all[t])
            dh = torch.baddbmm(dh_local[t], dz_feedback, w_motor_t)
        torch.mul(dh, hidden_slope[t], out=da[t])
        if t > 0 and not classic:
            grad_motor = torch.bmm(da[t], w_feedback_t)
    dz4[..., OUT_JOINTS] += dz_feedback_all.transpose(0, 1)
    g_out = torch.empty_like(W_out)
    g_out[:, :H] = torch.bmm(rollout.hidden_by_seed.transpose(1, 2), dz)
    g_out[:, H] = dz.sum(1)
    g_in = torch.matmul(static.T, da.sum(0))                   # words, features, bias
    # Joint and state inputs in one seed-major product (einsum's own permutes cost more).
    fed = torch.cat([rollout.joints_in, rollout.state[:T]], dim=-1).transpose(0, 1).reshape(S, T * N, 2 * J)
    g_fed = torch.bmm(fed.transpose(1, 2), da.transpose(0, 1).reshape(S, T * N, H))
    g_in[:, layout.in_joints] += g_fed[:, :J]
    g_in[:, layout.in_state] += g_fed[:, J:]
    return g_in.div_(N), g_out.div_(N)
