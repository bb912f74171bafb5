"""The evidence machinery: verdict rule, paired test, shuffled-label null, null stand-ins."""
import json

import numpy as np
import pytest

from grounding_lab import claims, nulls, stats
from grounding_lab.data import load_dataset

CLAIM = claims.CLAIMS[0]          # direction +1


def test_paired_test_on_a_known_case():
    # Ten seeds, every difference positive and distinct: W = 0, exact two-sided p = 2 / 2^10.
    b = np.linspace(0.1, 0.5, 10)
    a = b + np.arange(1, 11) / 100
    t = stats.paired_test(a, b)
    assert t["statistic"] == 0.0
    assert t["p"] == pytest.approx(2 / 2 ** 10)
    assert t["mean_difference"] == pytest.approx(0.055)
    assert stats.beats(t, +1) and not stats.beats(t, -1)


def test_paired_test_with_no_difference_is_no_evidence():
    x = np.full(25, 0.4)
    t = stats.paired_test(x, x.copy())
    assert t["p"] == 1.0 and t["nonzero"] == 0 and not stats.beats(t, +1)


def test_paired_test_rejects_unpaired_arrays():
    with pytest.raises(ValueError, match="equal-length"):
        stats.paired_test(np.zeros(3), np.zeros(4))


def test_trained_equal_to_a_null_is_not_shown():
    rng = np.random.default_rng(0)
    trained = rng.uniform(0.5, 0.9, 25)
    row = claims.verdict(CLAIM, trained, {n: trained.copy() for n in nulls.NULLS})
    assert row["verdict"] == claims.NOT_SHOWN
    assert all(t["p"] == 1.0 for t in row["tests"].values())


def test_trained_above_every_null_agrees_and_one_tied_null_spoils_it():
    rng = np.random.default_rng(1)
    trained = rng.uniform(0.8, 0.9, 25)
    low = {n: trained - rng.uniform(0.2, 0.4, 25) for n in nulls.NULLS}
    assert claims.verdict(CLAIM, trained, low)["verdict"] == claims.AGREES
    tied = dict(low, shuffled_labels=trained + rng.normal(0, 0.01, 25))
    row = claims.verdict(CLAIM, trained, tied)
    assert row["verdict"] == claims.NOT_SHOWN and not row["beats_null"]["shuffled_labels"]


def test_a_difference_against_the_papers_direction_is_not_shown():
    rng = np.random.default_rng(2)
    trained = rng.uniform(0.1, 0.2, 25)
    high = {n: trained + rng.uniform(0.2, 0.4, 25) for n in nulls.NULLS}
    row = claims.verdict(CLAIM, trained, high)
    assert row["verdict"] == claims.NOT_SHOWN
    assert all(t["p"] < 0.05 for t in row["tests"].values())


def test_a_missing_null_is_not_shown():
    trained = np.linspace(0.8, 0.9, 25)
    row = claims.verdict(CLAIM, trained, {"untrained": trained - 0.5})
    assert row["verdict"] == claims.NOT_SHOWN


def test_shuffled_labels_permute_the_words_and_nothing_else(data_path):
    dataset = load_dataset(data_path)
    before = json.dumps(dataset, sort_keys=True)
    shuffled = nulls.shuffle_labels(dataset, 7)
    assert json.dumps(dataset, sort_keys=True) == before            # the input is not touched
    words = lambda d, st: [(s["action_word"], s["object_word"]) for s in d["sequences"] if s["stage"] == st]
    for stage in (2, 3):
        old, new = words(dataset, stage), words(shuffled, stage)
        assert sorted(old) == sorted(new)                            # the same labels ...
        assert all(o != n for o, n in zip(old, new))                 # ... every one moved
    assert words(shuffled, 1) == words(dataset, 1)                   # stage I has none to move
    for s0, s1 in zip(dataset["sequences"], shuffled["sequences"]):
        rest = lambda s: {k: v for k, v in s.items() if k not in ("action_word", "object_word")}
        assert rest(s0) == rest(s1)
    assert {k: v for k, v in shuffled.items() if k not in ("sequences", "label_shuffle_seed")} == \
        {k: v for k, v in dataset.items() if k != "sequences"}
    assert json.dumps(nulls.shuffle_labels(dataset, 7)) == json.dumps(shuffled)   # seeded
    assert json.dumps(nulls.shuffle_labels(dataset, 8)) != json.dumps(shuffled)


def test_derangement_has_no_fixed_point():
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = nulls.derangement(12, rng)
        assert sorted(p) == list(range(12)) and not np.any(p == np.arange(12))


def test_claims_table_uses_every_null(data_path):
    rng = np.random.default_rng(3)
    keys = {c.metric for c in claims.CLAIMS} | {a for c in claims.CLAIMS for a in c.ablations}
    trained = {k: rng.uniform(0.4, 0.6, 5) for k in keys}
    measured = {"trained": trained, **{n: {k: v.copy() for k, v in trained.items()} for n in nulls.NULLS}}
    rows = claims.claims_table(measured)
    assert len(rows) == len(claims.CLAIMS)
    assert all(r["verdict"] == claims.NOT_SHOWN and set(r["tests"]) == set(nulls.NULLS) for r in rows)


def test_shares_that_tie_as_fractions_tie_in_the_test():
    # Per-seed shares k/12 reached by two float routes: equal fractions, different last bits.
    rng = np.random.default_rng(4)
    k = rng.integers(3, 12, 25)
    by_sum = np.array([sum([1 / 12] * int(n)) for n in k])
    b = (k - rng.integers(1, 3, 25)) / 12
    exact = stats.paired_test(k / 12, b)
    assert not np.array_equal(by_sum, k / 12)                     # the float routes differ ...
    assert stats.paired_test(by_sum, b)["p"] == exact["p"]          # ... and the test does not see it
    # With ties the normal approximation with the tie correction is used, not an exact no-ties p.
    from scipy import stats as sp
    assert exact["p"] == pytest.approx(sp.wilcoxon(k - (b * 12).round(), method="approx").pvalue)


def test_holm_holds_each_p_to_its_step_and_stops_at_the_first_failure():
    p = {"a": 0.001, "b": 0.013, "c": 0.02, "d": 0.04}
    out = stats.holm(p)
    assert out["a"] == (True, 0.05 / 4) and out["b"] == (True, 0.05 / 3)
    assert out["c"] == (True, 0.05 / 2) and out["d"] == (True, 0.05)
    out = stats.holm(dict(p, b=0.02, c=0.013))                       # the same p's, other names
    assert [out[k][0] for k in "abcd"] == [True, True, True, True]
    out = stats.holm(dict(p, b=0.018))                               # 0.018 > 0.05 / 3: stops there
    assert [out[k][0] for k in "abcd"] == [True, False, False, False]


def test_a_claim_that_passes_alone_is_not_shown_in_a_table_of_fourteen():
    rng = np.random.default_rng(5)
    trained = rng.uniform(0.5, 0.9, 12)
    # Ten of twelve seeds above each null (the 4th and 6th smallest differences below): W = 10,
    # exact p = 0.021 alone, over 0.05 / 14.
    d = np.arange(1, 13) / 100
    d[[3, 5]] *= -1
    weak = {n: trained - d for n in nulls.NULLS}
    alone = claims.verdict(CLAIM, trained, weak)
    assert 0.05 / 14 < alone["worst_p"] < 0.05 and alone["verdict"] == claims.AGREES
    strong = {n: trained - 0.3 - rng.uniform(0, 0.01, 12) for n in nulls.NULLS}
    rows = [dict(claims.tested(CLAIM, trained, strong), key="strong")] + \
        [dict(claims.tested(CLAIM, trained, weak), key=f"weak{i}") for i in range(13)]
    judged = {r["key"]: r for r in claims.judge(rows)}
    assert judged["strong"]["verdict"] == claims.AGREES
    assert judged["weak0"]["holm_threshold"] == pytest.approx(0.05 / 13)
    assert all(judged[f"weak{i}"]["verdict"] == claims.NOT_SHOWN for i in range(13))
    assert not any(judged["weak0"]["beats_null"].values())
