"""`jordan`: the paper's Jordan P-RNN (model.py), the reference model, behind the model interface.

Its training is the project's own: the fused engine (or the torch engine) of trainer.py, all
stages as stages.train_stages runs them. Only the hidden size is its own setting (Config.hidden):
a size-matched control is `jordan` with a larger hidden layer.
"""
import numpy as np
import torch

from .. import model_steps, trainer
from ..data import STEPS
from ..seed import init_weights

NAME = "jordan"
ANCHOR = "Stramandinoli, Marocco & Cangelosi 2017 (the paper this project implements)"
DEFAULTS = {"hidden": 13}
CONFIG_SETTINGS = ("hidden",)   # settings whose default is the Config's field of that name (--hidden of a preset)
# Its checkpoints and exports keep the paper pipeline's layout (w_in, w_out per stage; numpy_net.save),
# which every tool written before the model interface reads, and a plain `grounding_train` runs
# that pipeline (train.train_run, with its progress and metrics).
PAPER_FORMAT = True
ENGINE = "fused"


def init(config, model_config, layout, seeds, dtype, dataset=None, lower=None, upper=None):
    """dataset, lower, upper: unused (the interface passes them to every family)."""
    w_in, w_out = init_weights(seeds, model_config["hidden"], config.init_range, dtype, layout.n_in, layout.n_out)
    return {"w_in": w_in, "w_out": w_out}


def rollout(params, static, joints, closed_loop, layout, model_config=None):
    """model.rollout with one pattern set per network: static (S, N, n_in+1), joints (S, N, 13, J)."""
    w_in, w_out = params["w_in"], params["w_out"]
    S, N, J = static.shape[0], static.shape[1], layout.n_joint
    x = static[..., :layout.n_in]
    state = torch.full((S, N, J), 0.5, dtype=w_in.dtype)
    read = joints[:, :, 0]
    bias_in, bias_out = w_in[:, -1:, :], w_out[:, -1:, :]
    outs, hids = [], []
    for t in range(STEPS):
        x_t = torch.cat([x[..., :layout.in_joints.start], read, x[..., layout.in_joints.stop:layout.in_state.start],
                         state], -1)
        h = torch.sigmoid(x_t @ w_in[:, :-1] + bias_in)
        y = torch.sigmoid(h @ w_out[:, :-1] + bias_out)
        outs.append(y)
        hids.append(h)
        state = y[..., layout.out_joints]
        read = state if closed_loop else joints[:, :, t + 1]
    return torch.stack(outs), torch.stack(hids)


def _stage_params(r):
    from .params import StageParams
    return StageParams({"w_in": r.w_in, "w_out": r.w_out}, r.epochs, r.converged, r.mse_start, r.mse_end,
                       r.motor_mse_end, r.curve)


def train_stages(dataset, config, model_config, lower, upper, max_epochs=None, start=None, first_stage=1,
                 group_datasets=None, group_of=None, last_stage=3):
    from dataclasses import replace

    from ..stages import train_stages as jordan_stages
    config = replace(config, hidden=model_config["hidden"])
    if start is not None:
        start = (start["w_in"], start["w_out"])
    rs = jordan_stages(dataset, config, lower, upper, None, max_epochs, start, first_stage,
                       group_datasets=group_datasets, group_of=group_of, last_stage=last_stage)
    return [_stage_params(r) for r in rs]


def train_stage3(params, groups, group_of, config, model_config, max_epochs=None):
    r = trainer.train_networks(params["w_in"], params["w_out"], groups, group_of, config, max_epochs=max_epochs)
    return _stage_params(r)


def numpy_step(p, x, carry=None):
    """One step in numpy (model_steps.jordan, the live node's)."""
    return model_steps.jordan(p, x, carry)


def n_params_formula(layout, hidden):
    """Parameters of a Jordan net with `hidden` units on this layout (weights and biases)."""
    return (layout.n_in + 1) * hidden + (hidden + 1) * layout.n_out


def hidden_matching(layout, n):
    """The hidden size whose parameter count is nearest n (the size-matched control)."""
    return int(np.argmin([abs(n_params_formula(layout, h) - n) for h in range(1, 200)]) + 1)
