"""The three training stages in turn, with the stage I of `Config.stage_one`.

trainer.train_all_stages trains every stage with one config; this loop differs in two ways
the evidence needs: stage I may be the split of Sect. 5.1 (teacher-forced, stage_one.py),
and training may resume after stage I from given weights (the shuffled-label null shares
its stage I with the trained networks, so seed k of both differ only in II and III).
"""
import torch

from . import trainer
from .data import Layout, default_layout
from .seed import generator, init_weights
from .stage_one import stage_patterns


def initial_weights(config, layout=None):
    """Every seed's initial weights, sized for `layout` (data.Layout; default: the default lexicon's)."""
    dtype = getattr(torch, config.dtype)
    layout = layout or default_layout()
    return init_weights(trainer.seed_list(config), config.hidden, config.init_range, dtype, layout.n_in, layout.n_out)


def train_stages(dataset, config, lower, upper, progress=None, max_epochs=None, start=None, first_stage=1,
                 group_datasets=None, group_of=None, last_stage=3, **per_network):
    """StageResults for stages first_stage..3; start = (w_in, w_out) to begin from (default:
    the seeds' initial weights); last_stage: stop after it. group_datasets + group_of: network k trains on
    group_datasets[group_of[k]] (trainer.train_networks, one call for all); per_network:
    learning_rate / momentum arrays, one value per network (a grid in one call)."""
    trainer.keep_freed_memory()
    torch.set_num_threads(config.num_threads)
    torch.set_flush_denormal(True)   # saturated logistic units make denormals, 100x slower
    w_in, w_out = initial_weights(config, Layout.of(dataset)) if start is None else start
    noise_gen = generator(10_000_019 + config.first_seed)
    results = []
    for stage in range(first_stage, last_stage + 1):
        patterns, stage_config = stage_patterns(dataset, config, stage, lower, upper)
        step = (lambda n, a, s=stage: progress(s, n, a)) if progress else None
        if group_datasets is not None:
            groups = [stage_patterns(d, config, stage, lower, upper)[0] for d in group_datasets]
            r = trainer.train_networks(w_in, w_out, groups, group_of, stage_config, noise_gen, step, max_epochs,
                                       **per_network)
        else:
            r = trainer.train_stage(w_in, w_out, patterns, stage_config, noise_gen, step, max_epochs, **per_network)
        results.append(r)
        w_in, w_out = r.w_in, r.w_out
    return results
