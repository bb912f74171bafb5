"""`transfer`: grounding transfer through a movement code (Cangelosi & Riga 2006; an action code
learned from the movement itself).

The generator is the paper's Jordan net, trained exactly as `jordan` in stages I and II (seed k
has the same weights as jordan's seed k after stage II). What is added is how an abstract word
reaches it: an abstract word never enters the generator itself; it is carried over to the basic
action words, as Cangelosi & Riga's higher-order words inherit the grounding of basic ones:

    heard action word a (one-hot over the basic words B, then the abstract words W)
    effective basic words = a[B] + sum_w a[w] * softmax_b( log p(b | tool) + q_w . code(movement_b) )

- p(b | tool): an affordance model, a softmax regression from what is seen and named of the tool
  (object word, features) to the basic action word heard with it, learned from the stage II
  commands (which words were heard with which tool: data, not a rule);
- code(movement_b): a code of basic action b's own recorded movement (the robot's joints),
  computed by a learned encoder (a temporal convolution over the joint velocities, pooled over
  time: the mean and mean square of each channel), the same encoder for every movement;
- q_w: the abstract word's query, a direction in that code (its score is query_bound x
  tanh(q_w . code / query_bound); the default bound is far above any score reached, so it is
  the plain product).

Stage III trains the encoder and the queries only (the generator and the affordance model stay
as stage II left them): the routed mixture of the basic actions' recorded movements is trained
towards each heard abstract command's recorded movement (train_stage3). Nothing tells the
model which movements are iterative: the lexicon's `iterative` field is never read; if a shared
property of the movements (such as three cycles) is what the abstract words have in common, the
encoder can make it a direction q_w points to, and a tool never heard with the word then gets
its own action with that property.
"""
import numpy as np
import torch

from .. import model_steps
from ..seed import generator
from . import jordan

NAME = "transfer"
ANCHOR = ("Cangelosi & Riga 2006 (grounding transfer: higher-order words inherit the grounding of basic "
          "ones); the movement code: an action code learned from the movement itself")
DEFAULTS = {"hidden": 13, "channels": 8, "kernel": 3, "encoder_init": 0.3, "affordance_epochs": 2000,
            "affordance_lr": 0.1, "query_bound": 1e6, "routing_lr": 0.05,
            "routing_mse_threshold": 1e-6}
ROUTING = ("w_enc", "b_enc", "q")
SEED_OFFSET = 1_000_003        # the routing's initial weights come from their own generator
CARRIED_TO_BASIC = True        # a held-out command is as right as the generator's basic command it is carried to
ENGINE = "torch autograd, movement space (transfer.train_stage3)"
STAGE3_TRAINS = "the routing only (encoder, queries)"


def n_basic(dataset):
    return len(dataset["lexicon"]["actions"])


def movements(dataset, lower, upper, dtype):
    """(B, 13, J) the basic actions' recorded movements, normalised, lexicon order (stage II). An
    action the data set has no recording of (one learned later, stage IV) has none yet: zeros,
    until train_stage4 reads its recording; the affordance model, never having heard its word
    with a tool, gives it no weight meanwhile."""
    from ..data import STEPS, normalise
    by = {s["action"]: s for s in dataset["sequences"] if s["stage"] == 2}
    J = len(lower)
    return torch.tensor(np.array([normalise(by[a["name"]]["joints_rad"], lower, upper) if a["name"] in by
                                  else np.zeros((STEPS + 1, J)) for a in dataset["lexicon"]["actions"]]), dtype=dtype)


def init(config, model_config, layout, seeds, dtype, dataset=None, lower=None, upper=None):
    p = jordan.init(config, model_config, layout, seeds, dtype)
    B = layout.n_action - (n_abstract := _n_abstract(layout, dataset))
    K, k, J = model_config["channels"], model_config["kernel"], layout.n_joint
    r = model_config["encoder_init"]
    parts = {"w_aff": [], "w_enc": [], "b_enc": [], "q": []}
    for s in seeds:
        g = generator(SEED_OFFSET + s)
        u = lambda *shape, scale: (torch.rand(*shape, generator=g, dtype=torch.float64) * 2 - 1) * scale
        parts["w_aff"].append(u(layout.n_object + layout.n_feature + 1, B, scale=config.init_range))
        parts["w_enc"].append(u(k * J, K, scale=r))
        parts["b_enc"].append(u(1, K, scale=r))
        parts["q"].append(u(n_abstract, 2 * K, scale=config.init_range))
    p.update({n: torch.stack(v).to(dtype) for n, v in parts.items()})
    moves = movements(dataset, lower, upper, dtype)
    p["_moves"] = moves.expand(len(seeds), *moves.shape).clone()
    p["_bound"] = torch.full((len(seeds),), float(model_config["query_bound"]), dtype=dtype)
    return p


def _n_abstract(layout, dataset):
    if dataset is None:
        raise ValueError("the transfer model needs the dataset (its basic actions and their movements)")
    return len(dataset["lexicon"]["abstract_words"])


def codes(params):
    """(S, B, 2K) each basic action's movement code."""
    w, b, m = params["w_enc"], params["b_enc"], params["_moves"]
    k = w.shape[1] // m.shape[-1]
    v = (m[:, :, 1:] - m[:, :, :-1]) * 10.0                      # velocities, per 1/10 of the joint range
    L = v.shape[2] - k + 1
    win = torch.cat([v[:, :, i:i + L] for i in range(k)], -1)     # (S, B, L, kJ)
    z = win @ w[:, None] + b[:, None]                             # (S, B, L, K)
    return torch.cat([torch.tanh(z).mean(2), torch.log1p((z * z).mean(2))], -1)


def route(params, static, layout):
    """The effective input: abstract words carried over to the basic words; (S, N, n_in+1)."""
    B = params["w_aff"].shape[-1]
    a = static[..., layout.in_action]
    basic, abstract = a[..., :B], a[..., B:]
    tool = torch.cat([static[..., layout.in_object], static[..., layout.in_features],
                      torch.ones_like(static[..., :1])], -1)
    logp = torch.log_softmax(tool @ params["w_aff"], -1)                   # (S, N, B)
    bound = params["_bound"][:, None, None]
    score = bound * torch.tanh(params["q"] @ codes(params).transpose(1, 2) / bound)     # (S, W, B)
    alpha = torch.softmax(logp[:, :, None, :] + score[:, None], -1)       # (S, N, W, B)
    eff = basic + (abstract[..., None] * alpha).sum(2)
    x = static.clone()
    x[..., layout.in_action] = torch.cat([eff, torch.zeros_like(abstract)], -1)
    return x


def rollout(params, static, joints, closed_loop, layout, model_config=None):
    return jordan.rollout(params, route(params, static, layout), joints, closed_loop, layout)


def affordance_loss(params, tool_in, label):
    """(S,) cross-entropy of the heard basic word given the tool, over the stage II commands."""
    logp = torch.log_softmax(tool_in @ params["w_aff"], -1)               # (S, N, B)
    return -logp.gather(-1, label.expand(logp.shape[0], -1)[..., None]).squeeze(-1).mean(-1)


def train_affordance(params, patterns, model_config):
    """p(basic word | tool) from the stage II commands (words heard with each tool), Adam."""
    lay = patterns.layout
    B = params["w_aff"].shape[-1]
    st = patterns.static.to(params["w_aff"].dtype)
    tool_in = torch.cat([st[:, lay.in_object], st[:, lay.in_features], torch.ones(st.shape[0], 1, dtype=st.dtype)], -1)
    label = st[:, lay.in_action][:, :B].argmax(-1)
    w = params["w_aff"].detach().clone().requires_grad_(True)
    opt = torch.optim.Adam([w], lr=model_config["affordance_lr"])
    for _ in range(model_config["affordance_epochs"]):
        opt.zero_grad()
        affordance_loss({"w_aff": w}, tool_in[None], label[None]).sum().backward()
        opt.step()
    return dict(params, w_aff=w.detach())


BEFORE_STAGE3 = train_affordance     # the benchmark's stage III starts where stage II leaves it


def train_stage4(params, dataset, groups, group_of, config, model_config, lower, upper, max_epochs=None):
    """Words learned later, each part where stages I-III put it: the new actions' recordings join
    the movements the routing chooses among; the generator learns each group's stage I and II
    sequences as jordan does (its fused engine); the affordance model learns again which basic
    words each group's stage II commands paired with which tool (a group without rehearsal holds
    only the new ones, so it can forget the old pairs, as the generator can); the routing learns
    the group's abstract commands. Converged: both the generator and the routing met their rules."""
    from .params import StageParams, select
    dtype = params["w_in"].dtype
    S = len(group_of)
    moves = movements(dataset, lower, upper, dtype)
    p = dict(params, _moves=moves.expand(S, *moves.shape).clone())
    gen = jordan.train_stage3({"w_in": p["w_in"], "w_out": p["w_out"]}, [_rows(g, (1, 2)) for g in groups],
                              group_of, config, model_config, max_epochs)
    p.update(w_in=gen.params["w_in"], w_out=gen.params["w_out"])
    w_aff = p["w_aff"].clone()
    for g, pats in enumerate(groups):
        nets = np.flatnonzero(np.asarray(group_of) == g)
        if len(nets):
            w_aff[nets] = train_affordance(select(p, nets), _rows(pats, (2,)), model_config)["w_aff"]
    p["w_aff"] = w_aff
    r = train_stage3(p, groups, group_of, config, model_config, max_epochs)
    # the errors are the generator's (the movements made); epochs and converged count the routing too
    return StageParams(r.params, np.asarray(gen.epochs) + np.asarray(r.epochs),
                       np.asarray(gen.converged, bool) & np.asarray(r.converged, bool), gen.mse_start, gen.mse_end,
                       gen.motor_mse_end)


def _rows(pats, stages):
    """The patterns of these stages only."""
    import copy
    rows = [n for n, s in enumerate(pats.stage) if s in stages]
    p = copy.copy(pats)
    for k in ("static", "joints", "targets", "mask"):
        setattr(p, k, getattr(pats, k)[rows].clone())
    for k in ("names", "actions", "tools", "iterative", "stage"):
        setattr(p, k, [getattr(pats, k)[n] for n in rows])
    return p


def _abstract_rows(pats):
    """Stage III's training set as the routing sees it: its abstract commands. The generator stays
    fixed in stage III, so the basic commands' movements cannot change (their error is the stage II
    one) and only the abstract commands carry a gradient; the generator never hears an abstract
    word, so their action-word output (which would name the abstract word) carries no error."""
    p = _rows(pats, (3,))
    p.mask[:, pats.layout.outputs["action"]] = 0.0
    return p


def train_stages(dataset, config, model_config, lower, upper, max_epochs=None, start=None, first_stage=1,
                 group_datasets=None, group_of=None):
    from .. import data as data_mod
    from ..stage_one import stage_patterns
    from ..trainer import seed_list
    dtype = getattr(torch, config.dtype)
    layout = data_mod.Layout.of(dataset)
    seeds = seed_list(config)
    p0 = init(config, model_config, layout, seeds, dtype, dataset, lower, upper)
    out = []
    if first_stage <= 2:
        gen = jordan.train_stages(dataset, config, model_config, lower, upper, max_epochs, start, first_stage,
                                  last_stage=2)
        for r in gen:
            p = dict(start or p0, w_in=r.params["w_in"], w_out=r.params["w_out"])
            r.params = p
            out.append(r)
        pats2, _ = stage_patterns(dataset, config, 2, lower, upper)
        out[-1].params = train_affordance(out[-1].params, pats2, model_config)
        start = out[-1].params
    pats3, cfg3 = stage_patterns(dataset, config, 3, lower, upper)
    out.append(train_stage3(start, [pats3], np.zeros(len(seeds), int), cfg3, model_config, max_epochs))
    return out


def train_stage3(params, groups, group_of, config, model_config, max_epochs=None, curve_every=10):
    """Stage III: the encoder and the queries learn what each heard abstract command refers to among
    the robot's own movements. The routed mixture of the basic actions' recorded movements,
    sum_b alpha_b movement_b, is trained towards the command's recorded movement (its training
    target), every network on its own pattern set, Adam (routing_lr), each network frozen once the
    mixture's MSE over joints and steps is <= routing_mse_threshold (or at max_epochs). That
    threshold is the family's own: two actions of one tool differ by an MSE of the order of 1e-3
    (normalised joints), so the preset's 0.001 would accept a half-way blend of the two; at 1e-6 a
    blend holds at least about 98% of the right movement."""
    from .params import StageParams
    from .torch_train import pack
    dtype = params["w_in"].dtype
    groups = [_abstract_rows(g) for g in groups]
    static, joints, _, mask, count = pack(groups, group_of, dtype)
    layout = groups[0].layout
    B = params["w_aff"].shape[-1]
    valid = (mask.sum(-1) > 0).to(dtype)                                   # (S, N) padded rows: 0
    max_epochs = config.max_epochs if max_epochs is None else max_epochs
    S = static.shape[0]
    p = {k: v.detach().clone() for k, v in params.items()}
    for k in ROUTING:
        p[k].requires_grad_(True)
    m1 = {k: torch.zeros_like(p[k]) for k in ROUTING}
    m2 = {k: torch.zeros_like(p[k]) for k in ROUTING}
    b1, b2 = config.adam_betas
    lr = model_config["routing_lr"]
    active = torch.ones(S, dtype=torch.bool)
    epochs, converged = np.full(S, max_epochs), np.zeros(S, bool)
    curve, start = [], None
    for epoch in range(max_epochs + 1):
        alpha = route(p, static, layout)[..., layout.in_action][..., :B]          # (S, N, B)
        mix = torch.einsum("snb,sbtj->sntj", alpha, p["_moves"])
        mse = (((mix - joints) ** 2).mean((2, 3)) * valid).sum(1) / count
        m = mse.detach().numpy()
        start = m.copy() if start is None else start
        if epoch % curve_every == 0:
            curve.append(m.copy())
        newly = (m <= model_config["routing_mse_threshold"]) & active.numpy()
        if newly.any():
            epochs[newly], converged[newly] = epoch, True
            active &= ~torch.from_numpy(newly)
        if epoch == max_epochs or not active.any():
            break
        grads = torch.autograd.grad(mse.sum(), [p[k] for k in ROUTING])
        keep = active.to(dtype)
        with torch.no_grad():
            for k, g in zip(ROUTING, grads):
                kk = keep.view(S, *([1] * (g.dim() - 1)))
                m1[k].mul_(b1).add_(g, alpha=1 - b1)
                m2[k].mul_(b2).addcmul_(g, g, value=1 - b2)
                t = epoch + 1
                p[k] -= kk * lr * (m1[k] / (1 - b1 ** t)) / ((m2[k] / (1 - b2 ** t)).sqrt() + 1e-8)
    p = {k: v.detach() for k, v in p.items()}
    return StageParams(p, epochs, converged, start, m, m, np.array(curve))


def numpy_step(p, x, carry=None):
    """One step in numpy (model_steps.transfer, the live node's)."""
    return model_steps.transfer(p, x, carry)
