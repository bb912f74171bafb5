"""Tests paired over seeds and 95% intervals over seeds.

Seed k of every condition starts from the same initial weights (seed.init_weights), so two
conditions are compared seed by seed: a Wilcoxon signed-rank test on the per-seed
differences (two-sided; scipy's exact distribution for small samples without ties, the
normal approximation with the tie correction otherwise), and the direction read from the
mean difference.

Ties are ties: a share such as 5/6 - 4/6 and 3/6 - 2/6 differ in the last float bit, which
would rank them apart and report an exact no-ties p. The differences are rounded to
RESOLUTION first, far below any real difference of the figures tested (shares of at most a
few hundred trials, DTW distances), so equal fractions tie.

A table of claims is judged together: holm() applies the Holm-Bonferroni step-down
correction across its claims, so the chance of any false "agrees" in a table is at most ALPHA.
"""
import numpy as np
from scipy import stats

ALPHA = 0.05
RESOLUTION = 1e-9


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
    d = np.round(a - b, 9)          # RESOLUTION: ties as ties
    nonzero = int(np.count_nonzero(d))
    out = {"test": "Wilcoxon signed-rank, two-sided, paired over seeds", "n": int(len(d)),
           "nonzero": nonzero, "mean_difference": float(d.mean())}
    if nonzero == 0:
        return dict(out, statistic=0.0, p=1.0)
    r = stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided")
    return dict(out, statistic=float(r.statistic), p=float(r.pvalue))


def beats(test, direction, alpha=ALPHA):
    """True when a paired test shows a difference in `direction` (+1: a > b, -1: a < b)."""
    return test["p"] < alpha and np.sign(test["mean_difference"]) == direction


def holm(p_values, alpha=ALPHA):
    """Holm-Bonferroni over one table: {key: p} -> {key: (rejected, threshold)}.

    The smallest p is held to alpha / m, the next to alpha / (m - 1), ...; the first that
    fails its threshold stops the procedure, and it and every larger p are not rejected."""
    order = sorted(p_values, key=lambda k: (p_values[k], k))
    m, out, still = len(order), {}, True
    for rank, key in enumerate(order):
        threshold = alpha / (m - rank)
        still = still and p_values[key] < threshold
        out[key] = (still, threshold)
    return out
