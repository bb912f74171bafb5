"""Tests paired over seeds and 95% intervals over seeds.

Seed k of every condition starts from the same initial weights (seed.init_weights), so two
conditions are compared seed by seed: a Wilcoxon signed-rank test on the per-seed
differences (two-sided; scipy's exact distribution for small samples without ties), and
the direction read from the mean difference.
"""
import numpy as np
from scipy import stats

ALPHA = 0.05


def t_interval(x):
    """Mean and 95% t-interval over seeds."""
    x = np.asarray(x, float)
    m = float(x.mean())
    if len(x) < 2 or np.all(x == x[0]):
        return {"mean": m, "ci95": [m, m]}
    half = float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return {"mean": m, "ci95": [m - half, m + half]}


def bootstrap_interval(x, n_boot=10_000, seed=0):
    """Mean and 95% percentile-bootstrap interval over seeds (seeded, so reproducible)."""
    x = np.asarray(x, float)
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, len(x), size=(n_boot, len(x)))].mean(1)
    return {"mean": float(x.mean()), "ci95": [float(np.quantile(means, 0.025)), float(np.quantile(means, 0.975))]}


def paired_test(a, b):
    """Wilcoxon signed-rank test of a against b, paired by position (seed).

    Returns the test name, its statistic, the two-sided p, the mean of a - b and the number
    of seeds whose difference is not zero. All differences zero: no evidence, p = 1.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired test needs two equal-length 1-D arrays, got {a.shape} and {b.shape}")
    d = a - b
    nonzero = int(np.count_nonzero(d))
    out = {"test": "Wilcoxon signed-rank, two-sided, paired over seeds", "n": int(len(d)),
           "nonzero": nonzero, "mean_difference": float(d.mean())}
    if nonzero == 0:
        return dict(out, statistic=0.0, p=1.0)
    r = stats.wilcoxon(a, b, zero_method="wilcox", alternative="two-sided")
    return dict(out, statistic=float(r.statistic), p=float(r.pvalue))


def beats(test, direction, alpha=ALPHA):
    """True when a paired test shows a difference in `direction` (+1: a > b, -1: a < b)."""
    return test["p"] < alpha and np.sign(test["mean_difference"]) == direction
