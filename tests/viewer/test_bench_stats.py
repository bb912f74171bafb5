"""The viewer benchmark's intervals and verdicts (icub_viewer/bench_stats.py), without a graph."""
import numpy as np

from icub_tools.bench_stats import paired_ratio_interval, ratio_interval, verdict

RNG = np.random.default_rng(7)


def test_equal_conditions_give_an_interval_around_one_and_within():
    off = RNG.normal(1.5, 0.05, 200)
    on = RNG.normal(1.5, 0.05, 200)
    low, high = ratio_interval(on, off)
    assert low < 1.0 < high and high - low < 0.05
    assert verdict((low, high)) == 'within'


def test_a_doubled_latency_is_outside():
    off = RNG.normal(1.5, 0.2, 24)
    interval = ratio_interval(off * 2.0, off)
    assert 1.6 < interval[0] < 2.0 < interval[1] < 2.4
    assert verdict(interval) == 'outside'


def test_a_few_noisy_commands_are_undecided():
    off = RNG.lognormal(0.3, 0.6, 6)
    on = RNG.lognormal(0.35, 0.6, 6)
    assert verdict(ratio_interval(on, off)) == 'undecided'


def test_the_interval_is_the_same_for_the_same_seed():
    off, on = RNG.normal(2, 0.3, 24), RNG.normal(2.2, 0.3, 24)
    assert ratio_interval(on, off, seed=3) == ratio_interval(on, off, seed=3)


def test_per_round_ratios_are_paired():
    # A load that drifts over the rounds falls on both phases of a round: the ratio stays 0.9.
    off = np.array([100.0, 80.0, 60.0, 90.0])
    low, high = paired_ratio_interval(off * 0.9, off)
    assert low == high == 0.9
    assert verdict((low, high)) == 'within'
    assert verdict(paired_ratio_interval(off * 0.8, off)) == 'outside'


def test_too_little_to_tell_is_undecided():
    assert ratio_interval([1.0], [1.0, 2.0]) is None
    assert paired_ratio_interval([1.0, 2.0], [1.0]) is None
    assert paired_ratio_interval([90.8, 94.3], [96.7, 98.9]) is None  # two rounds: no interval
    assert verdict(None) == 'undecided'


def test_pooled_runs_narrow_the_interval_and_keep_each_run_apart():
    from icub_tools.bench_stats import pooled_ratio_interval
    # Three runs on hosts of different speed, the same 10% slower with the viewer in each.
    offs = [RNG.lognormal(np.log(scale), 0.4, 60) for scale in (0.7, 1.0, 1.4)]
    ons = [RNG.lognormal(np.log(scale * 1.1), 0.4, 60) for scale in (0.7, 1.0, 1.4)]
    one = ratio_interval(ons[0], offs[0])
    pooled = pooled_ratio_interval(ons, offs)
    assert pooled[0] < 1.1 < pooled[1]
    assert pooled[1] - pooled[0] < one[1] - one[0]
    assert pooled_ratio_interval(ons, offs, seed=3) == pooled_ratio_interval(ons, offs, seed=3)
    assert pooled_ratio_interval(ons[:2], offs) is None and pooled_ratio_interval([], []) is None
