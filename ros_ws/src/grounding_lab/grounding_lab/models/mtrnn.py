"""`mtrnn`: a multiple-timescale recurrent network (Yamashita & Tani 2008; Zhong, Peniak, Tani, Ogata
& Cangelosi 2019 on iCub, novel noun-verb combinations through slow and fast units).

One recurrent layer of leaky-integrator tanh units: `fast` units with time constant tau_fast and
`slow` ones with tau_slow, fully connected to each other and to the Jordan net's input (words,
proprioception, object word, features, state units: the same layout, so the same evaluation):

    u(t) = (1 - 1/tau) u(t-1) + (1/tau) ([x(t), 1, h(t-1)] W),   h = tanh(u),   u(-1) = 0
    y(t) = logistic([h(t), 1] W_out)

The slow units integrate over several steps, so a command's words can set a slowly changing
context while the fast units produce the movement; the hope (Zhong et al.) is that the two
timescales separate what to do from how. All of it is trained in the three stages, the loss
and stopping rule of models/torch_train.py.
"""
import numpy as np
import torch

from .. import model_steps
from ..data import STEPS
from ..seed import generator

NAME = "mtrnn"
ANCHOR = "Zhong, Peniak, Tani, Ogata & Cangelosi 2019 (Autonomous Robots 43:1271); Yamashita & Tani 2008"
DEFAULTS = {"fast": 16, "slow": 8, "tau_fast": 2.0, "tau_slow": 6.0}
TRAINED = ("w", "w_out")
SEED_OFFSET = 2_000_003
ENGINE = "torch autograd (models/torch_train.py)"


def init(config, model_config, layout, seeds, dtype, dataset=None, lower=None, upper=None):
    H = model_config["fast"] + model_config["slow"]
    taus = [model_config["tau_fast"]] * model_config["fast"] + [model_config["tau_slow"]] * model_config["slow"]
    tau = torch.tensor(taus, dtype=dtype)
    w, w_out = [], []
    for s in seeds:
        g = generator(SEED_OFFSET + s)
        u = lambda *shape, scale: (torch.rand(*shape, generator=g, dtype=torch.float64) * 2 - 1) * scale
        w.append(torch.cat([u(layout.n_in + 1, H, scale=config.init_range), u(H, H, scale=1.0 / np.sqrt(H))]))
        w_out.append(u(H + 1, layout.n_out, scale=config.init_range))
    return {"w": torch.stack(w).to(dtype), "w_out": torch.stack(w_out).to(dtype),
            "_tau": tau.expand(len(seeds), H).clone()}


def rollout(params, static, joints, closed_loop, layout, model_config=None):
    w, w_out, tau = params["w"], params["w_out"], params["_tau"]
    S, N, J, H = static.shape[0], static.shape[1], layout.n_joint, w.shape[-1]
    n_x = layout.n_in + 1
    x = static[..., :layout.n_in]
    ones = torch.ones(S, N, 1, dtype=w.dtype)
    state = torch.full((S, N, J), 0.5, dtype=w.dtype)
    read = joints[:, :, 0]
    u = torch.zeros(S, N, H, dtype=w.dtype)
    h = torch.zeros(S, N, H, dtype=w.dtype)
    leak = (1.0 / tau)[:, None, :]
    outs, hids = [], []
    for t in range(STEPS):
        x_t = torch.cat([x[..., :layout.in_joints.start], read, x[..., layout.in_joints.stop:layout.in_state.start],
                         state, ones], -1)
        pre = x_t @ w[:, :n_x] + h @ w[:, n_x:]
        u = (1 - leak) * u + leak * pre
        h = torch.tanh(u)
        y = torch.sigmoid(h @ w_out[:, :-1] + w_out[:, -1:])
        outs.append(y)
        hids.append(h)
        state = y[..., layout.out_joints]
        read = state if closed_loop else joints[:, :, t + 1]
    return torch.stack(outs), torch.stack(hids)


def _train(params, groups, group_of, config, layout, max_epochs, closed_loop):
    from .params import StageParams
    from .torch_train import pack, train
    dtype = params["w"].dtype
    static, joints, targets, mask, count = pack(groups, group_of, dtype)
    ro = lambda p, s, j, c: rollout(p, s, j, c, layout)
    p, rec = train(ro, params, TRAINED, static, joints, targets, mask, count, config, closed_loop, layout, max_epochs)
    return StageParams(p, **rec)


def train_stages(dataset, config, model_config, lower, upper, max_epochs=None, start=None, first_stage=1,
                 group_datasets=None, group_of=None):
    from ..data import Layout
    from ..stage_one import stage_patterns
    from ..trainer import seed_list
    dtype = getattr(torch, config.dtype)
    layout = Layout.of(dataset)
    seeds = seed_list(config)
    params = init(config, model_config, layout, seeds, dtype) if start is None else start
    out = []
    for stage in range(first_stage, 4):
        pats, cfg = stage_patterns(dataset, config, stage, lower, upper)
        r = _train(params, [pats], np.zeros(len(seeds), int), cfg, layout, max_epochs, cfg.closed_loop_training)
        out.append(r)
        params = r.params
    return out


def train_stage3(params, groups, group_of, config, model_config, max_epochs=None):
    return _train(params, groups, group_of, config, groups[0].layout, max_epochs, config.closed_loop_training)


def numpy_step(p, x, carry=None):
    """One step in numpy (model_steps.mtrnn, the live node's)."""
    return model_steps.mtrnn(p, x, carry)
