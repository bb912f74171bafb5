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
