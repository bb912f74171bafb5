"""The model interface: every model family behind one set of functions.

A model family is a module here with

    NAME, ANCHOR                       # its name (grounding_train --model NAME) and why it exists (docs/models.md)
    DEFAULTS                           # its own configuration (a dict; a checkpoint stores it)
    init(config, model_config, layout, seeds, dtype, dataset, lower, upper) -> params
                                       # {name: (S, ...) tensor}, seed k as alone
    rollout(params, static, joints, closed_loop, layout, model_config)
        -> (outputs (T, S, N, n_out), hidden (T, S, N, H))
    train_stages(dataset, config, model_config, lower, upper, ...) -> [StageParams] for stages I..III
    train_stage3(params, groups, group_of, config, model_config, ...) -> StageParams   (held-out folds, nulls)
    train_stage4(params, dataset, groups, ...) -> StageParams       # optional: new words learned later
    numpy_step(p, x, carry) -> (outputs, hidden, carry)             # one seed, one step, no torch (live node)
    ENGINE                             # what trains it (the benchmark names it)

and, where it differs from the default, what the shared code asks of a family instead of its name:

    CONFIG_SETTINGS = ()               # settings whose default is the Config's field of that name
    PAPER_FORMAT = False               # checkpoints in the paper pipeline's layout (jordan)
    CARRIED_TO_BASIC = False           # a held-out command is carried to a basic one (transfer): the
                                       # report names the basic commands' accuracy as its bound
    STAGE3_TRAINS = "every weight"     # what stage III trains
    BEFORE_STAGE3 = None               # f(params, stage II patterns, model_config) -> params: what
                                       # stage II leaves besides the weights (transfer's affordances)

`static` is (S, N, n_in + 1) (words, features, bias; joints and state 0) and `joints`
(S, N, 13, J) normalised: one pattern set per network, so seeds x folds x nulls train in one
batch. The input and output layouts are the Jordan net's (data.Layout) for every model, so
evaluation, ablations (silencing input groups), nulls and reports need no per-model code:
they call `rollout` through `run` below. The lexicon's `iterative` field is never an input
of any model (patterns.py builds the inputs from the words, the features and the joints).
"""
import numpy as np
import torch

from . import jordan, mtrnn, transfer
from .params import StageParams, n_params, repeat, select, to  # noqa: F401  (the interface's names)

FAMILIES = {m.NAME: m for m in (jordan, transfer, mtrnn)}
# The paper's network: every other family is tested against it, its size-matched control is it at
# another hidden size, and a checkpoint that names no model (made before this interface) is it.
REFERENCE = jordan.NAME


def get(name):
    if name not in FAMILIES:
        raise ValueError(f"unknown model {name!r}; choose one of {sorted(FAMILIES)}")
    return FAMILIES[name]


def trait(name, attribute):
    """A family's answer to one of the optional questions above (its default where it has none)."""
    return getattr(get(name), attribute, TRAITS[attribute])


TRAITS = {"CONFIG_SETTINGS": (), "PAPER_FORMAT": False, "CARRIED_TO_BASIC": False, "STAGE3_TRAINS": "every weight",
          "BEFORE_STAGE3": None}


def model_config(name, overrides=None, config=None):
    """The family's DEFAULTS with overrides; a setting in its CONFIG_SETTINGS defaults to the
    Config's (jordan's hidden size)."""
    fam = get(name)
    mc = dict(fam.DEFAULTS)
    if config is not None:
        mc.update({k: getattr(config, k) for k in trait(name, "CONFIG_SETTINGS")})
    unknown = set(overrides or {}) - set(mc)
    if unknown:
        raise ValueError(f"model {name!r} has no setting(s) {sorted(unknown)}; it has {sorted(mc)}")
    mc.update(overrides or {})
    return mc


def config_for(config, model_config):
    """The Config a run of this model trains under: its hidden size is the model's, where it has
    one, so the checkpoint's Config says what the network was trained with."""
    from dataclasses import replace
    return replace(config, hidden=model_config["hidden"]) if "hidden" in model_config else config


def train_stage4(name, params, dataset, groups, group_of, config, model_config, lower, upper, max_epochs=None):
    """Stage IV: networks that have learned stages I-III learn words added later, network k on
    groups[group_of[k]] (the new words' sequences, with or without the old ones rehearsed); dataset
    holds them. A family whose stage III trains every weight on whatever it is given learns them
    the same way (jordan, mtrnn); one that differs has its own train_stage4 (transfer)."""
    fam = get(name)
    if hasattr(fam, "train_stage4"):
        return fam.train_stage4(params, dataset, groups, group_of, config, model_config, lower, upper, max_epochs)
    return fam.train_stage3(params, groups, group_of, config, model_config, max_epochs=max_epochs)


def run(name, params, patterns, closed_loop=True, model_config=None):
    """Every network on one pattern set (N sequences, the same for all S networks), no grad."""
    fam = get(name)
    S = next(iter(params.values())).shape[0]
    dtype = next(iter(params.values())).dtype
    static = patterns.static.to(dtype).expand(S, *patterns.static.shape)
    joints = patterns.joints.to(dtype).expand(S, *patterns.joints.shape)
    with torch.no_grad():
        return fam.rollout(params, static, joints, closed_loop, patterns.layout, model_config or fam.DEFAULTS)


def numpy_rollout(name, p, x_static, joints0, layout, closed_loop_rows=None):
    """One seed closed loop in numpy from its static input (n_in,) and start joints (J,): the live
    node's loop (tests hold it equal to `run`). Returns outputs (T, n_out)."""
    fam = get(name)
    from ..data import STEPS
    joints, state, carry, outs = np.asarray(joints0, float), np.full(layout.n_joint, 0.5), None, []
    for _ in range(STEPS):
        x = np.array(x_static[:layout.n_in], float)
        x[layout.in_joints], x[layout.in_state] = joints, state
        y, _, carry = fam.numpy_step(p, x, carry)
        outs.append(y)
        state = joints = y[layout.out_joints]
    return np.array(outs)
