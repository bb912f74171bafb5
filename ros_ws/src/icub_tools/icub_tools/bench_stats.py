"""How sure the viewer benchmark is of its ratios: bootstrap intervals and a three-way verdict.

A ratio of two medians of 24 commands each moves from run to run by more than the issue's 10%
(docs/viewer.md, runs 11-15), so the benchmark prints, beside each ratio on/off, a 95% interval
and whether the whole interval lies within the bound, outside it, or across it.
"""
from __future__ import annotations

import numpy as np

BOUND = 0.10      # the criterion: on and off differ by 10% or less
RESAMPLES = 4000
LEVEL = 0.95
MIN_ROUNDS = 4    # fewer per-round ratios give an interval that is only their min and max


def ratio_interval(on, off, statistic=np.median, seed: int = 0) -> tuple[float, float] | None:
    """A percentile-bootstrap interval of statistic(on) / statistic(off), each condition
    resampled on its own (the commands of the two conditions are not paired)."""
    on, off = np.asarray(on, dtype=float), np.asarray(off, dtype=float)
    if on.size < 2 or off.size < 2:
        return None
    rng = np.random.default_rng(seed)
    a = statistic(rng.choice(on, (RESAMPLES, on.size)), axis=1)
    b = statistic(rng.choice(off, (RESAMPLES, off.size)), axis=1)
    ratios = a[b > 0] / b[b > 0]
    return _central(ratios)


def pooled_ratio_interval(on_runs, off_runs, statistic=np.median, seed: int = 0) -> tuple[float, float] | None:
    """ratio_interval over several runs of the benchmark pooled: each run's commands are
    resampled within that run (a stratified bootstrap), so a run that met a busier host
    weighs by its commands, and the difference between runs is not read as noise within one."""
    on_runs = [np.asarray(values, dtype=float) for values in on_runs]
    off_runs = [np.asarray(values, dtype=float) for values in off_runs]
    if len(on_runs) != len(off_runs) or not on_runs or any(v.size < 2 for v in on_runs + off_runs):
        return None
    rng = np.random.default_rng(seed)
    pool = lambda runs: np.concatenate([v[rng.integers(0, v.size, (RESAMPLES, v.size))] for v in runs], axis=1)  # noqa: E731
    a, b = statistic(pool(on_runs), axis=1), statistic(pool(off_runs), axis=1)
    return _central(a[b > 0] / b[b > 0])


def paired_ratio_interval(on, off, seed: int = 0) -> tuple[float, float] | None:
    """A bootstrap interval of the mean of per-round ratios on_k / off_k: each round's off and
    on phases ran next to each other, so a change of the machine's load falls on both."""
    on, off = np.asarray(on, dtype=float), np.asarray(off, dtype=float)
    if on.size != off.size or on.size < MIN_ROUNDS or np.any(off <= 0):
        return None
    ratios = on / off
    rng = np.random.default_rng(seed)
    means = rng.choice(ratios, (RESAMPLES, ratios.size)).mean(axis=1)
    return _central(means)


def _central(samples) -> tuple[float, float]:
    """The central LEVEL share of bootstrap samples, as (low, high)."""
    tail = (1.0 - LEVEL) / 2 * 100
    return round(float(np.percentile(samples, tail)), 3), round(float(np.percentile(samples, 100 - tail)), 3)


def verdict(interval: tuple[float, float] | None, bound: float = BOUND) -> str:
    """'within' when the whole interval lies in [1 - bound, 1 + bound], 'outside' when none of
    it does, 'undecided' when it straddles an edge (or there was too little to tell)."""
    if interval is None:
        return 'undecided'
    low, high = interval
    if 1.0 - bound <= low and high <= 1.0 + bound:
        return 'within'
    if high < 1.0 - bound or low > 1.0 + bound:
        return 'outside'
    return 'undecided'
