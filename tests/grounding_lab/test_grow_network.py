"""The network grows (grounding_lab.grow_network): a new word adds exactly its units, old
commands are answered as before, a known word is refused, and a grown network learns."""
import json
import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from grounding_lab import grow_network as grow
from grounding_lab.config import get_preset
from grounding_lab.data import Layout, check_words, load_dataset, normalisation_limits, stage_sequences
from grounding_lab.grow_network import as_run, trials
from grounding_lab.patterns import build_patterns
from grounding_lab.scoring import run as roll
from grounding_lab.seed import init_weights
from grounding_lab.stage4 import new_actions
from grounding_lab.stages import train_stages

SEEDS = [0, 1, 2]
TOLERANCE = 1e-12       # float64: the same sums with zeros added, in another order at most


@pytest.fixture(scope="module")
def data(data_path):
    dataset = load_dataset(data_path)
    new = new_actions(dataset)
    return dataset, new, grow.without_actions(dataset, new)


def weights(layout, scale=1.5):
    """Weights far from zero, so every unit matters (growth must not depend on training)."""
    return init_weights(SEEDS, 13, scale, torch.float64, layout.n_in, layout.n_out)


def outputs(w, dataset, seqs, closed_loop, limits):
    config = get_preset("default", dtype="float64")
    pats = build_patterns(dataset, seqs, config, *limits)
    return roll(w[0], w[1], pats, closed_loop).outputs, pats.layout


def test_the_base_layout_never_held_the_new_words_and_growth_adds_exactly_their_units(data):
    dataset, new, old = data
    check_words(old, "the data set without the new actions")      # a data set as the contract has it
    lo, la = Layout.of(old), Layout.of(dataset)
    gone = set(new) | {a["tool"] for a in dataset["lexicon"]["actions"] if a["name"] in new}
    assert not gone & (set(lo.action_words) | set(lo.object_words))
    rows, cols = grow.new_units(lo, la)
    assert len(rows) == len(cols) == len(gone)
    assert (la.n_in - lo.n_in, la.n_out - lo.n_out) == (len(gone), len(gone))
    names = grow.input_units(la)
    assert {names[r][1] for r in rows} == gone
    g_in, g_out = grow.grow_weights(*weights(lo), lo, la, SEEDS)
    assert g_in.shape == (3, la.n_in + 1, 13) and g_out.shape == (3, 14, la.n_out)


@pytest.mark.parametrize("word,kind", [("TAP", "action"), ("SPOON", "object"), ("DO", "abstract")])
def test_one_word_adds_one_input_and_one_output_unit_where_its_group_ends(data, word, kind):
    _, _, old = data
    lo = Layout.of(old)
    abstract = old["lexicon"]["abstract_words"]
    w_in, w_out = weights(lo)
    g_in, g_out, la = grow.grow_word(w_in, w_out, lo, word.lower(), kind, SEEDS, abstract)
    assert (la.n_in, la.n_out, la.n_feature, la.n_joint) == (lo.n_in + 1, lo.n_out + 1, lo.n_feature, lo.n_joint)
    group = la.object_words if kind == "object" else la.action_words
    if kind == "action":
        assert la.action_words == lo.action_words[:-len(abstract)] + (word,) + tuple(abstract)
    else:
        assert group == (lo.object_words if kind == "object" else lo.action_words) + (word,)
    (r,), (c,) = grow.new_units(lo, la)
    rows, cols = grow.unit_map(lo, la)
    assert torch.equal(g_in[:, rows], w_in) and torch.equal(g_out[:, :, cols], w_out)   # bit for bit
    assert float(g_in[:, r].abs().max()) <= 0.1
    for k, s in enumerate(SEEDS):
        assert torch.equal(g_in[k, r], grow.input_row(s, word, 13, 0.1))
    assert torch.equal(g_out[:, :13, c], torch.zeros(3, 13, dtype=torch.float64))
    assert torch.allclose(g_out[:, 13, c], torch.full((3,), math.log(0.01 / 0.99), dtype=torch.float64))


def test_the_grown_network_answers_old_commands_as_the_old_one(data):
    dataset, new, old = data
    lo, la = Layout.of(old), Layout.of(dataset)
    w = weights(lo)
    grown = grow.grow_weights(*w, lo, la, SEEDS)
    seqs = stage_sequences(old, (1, 2, 3))
    config = get_preset("default", dtype="float64")
    limits = normalisation_limits(dataset, config)      # every network's (the whole data set's)
    for closed in (True, False):
        y_old, _ = outputs(w, old, seqs, closed, limits)
        y_new, _ = outputs(grown, dataset, seqs, closed, limits)
        _, cols = grow.unit_map(lo, la)
        assert float((y_new[..., cols] - y_old).abs().max()) <= TOLERANCE
        added = [c for c in range(la.n_out) if c not in cols]
        assert torch.allclose(y_new[..., added], torch.full_like(y_new[..., added], 0.01))
    for word, kind in (("TAP", "action"), ("SPOON", "object"), ("DO", "abstract")):
        one = grow.grow_word(*w, lo, word, kind, SEEDS, old["lexicon"]["abstract_words"])
        pats = build_patterns(old, seqs, config, *limits)
        wide = replace(pats, static=torch.zeros(len(seqs), one[2].n_in + 1, dtype=torch.float64), layout=one[2])
        wide.static[:, grow.unit_map(lo, one[2])[0]] = pats.static
        _, cols = grow.unit_map(lo, one[2])
        y1 = roll(one[0], one[1], wide, True).outputs[..., cols]
        assert float((y1 - roll(*w, pats, True).outputs).abs().max()) <= TOLERANCE


def test_the_new_input_weights_are_the_same_alone_or_among_others(data):
    dataset, _, old = data
    lo, la = Layout.of(old), Layout.of(dataset)
    g_all, _ = grow.grow_weights(*weights(lo), lo, la, SEEDS)
    g_one, _, l_one = grow.grow_word(*weights(lo), lo, "BRUSH", "object", SEEDS)
    r_all = grow.input_units(la).index(("object", "BRUSH"))
    r_one = grow.input_units(l_one).index(("object", "BRUSH"))
    assert torch.equal(g_all[:, r_all], g_one[:, r_one])


@pytest.mark.parametrize("word,kind", [("CHOP", "action"), ("knife", "action"), ("USE", "abstract"),
                                       ("KNIFE", "object")])
def test_a_word_already_in_the_lexicon_is_refused_in_one_line(data, word, kind):
    _, _, old = data
    lo = Layout.of(old)
    with pytest.raises(ValueError, match="already in the lexicon") as e:
        grow.grow_word(*weights(lo), lo, word, kind, SEEDS, old["lexicon"]["abstract_words"])
    assert "\n" not in str(e.value) and word.upper() in str(e.value)


def test_bad_growth_is_refused(data):
    dataset, _, old = data
    lo, la = Layout.of(old), Layout.of(dataset)
    with pytest.raises(ValueError, match="one of action, object, abstract"):
        grow.add_word(lo, "TAP", "verb")
    with pytest.raises(ValueError, match="only adds"):
        grow.grow_weights(*weights(la), la, lo, SEEDS)
    blob = {"config": get_preset("default").to_dict(), "seeds": SEEDS, "features": dataset["features"],
            "action_words": dataset["action_words"], "object_words": dataset["object_words"],
            "joint_names": dataset["joint_names"], "stages": [dict(zip(("w_in", "w_out"), weights(la)))]}
    with pytest.raises(ValueError, match="nothing to grow"):
        grow.grow_checkpoint(blob, dataset)


def test_stage_iv_on_the_grown_network_learns_the_new_commands_above_the_before_teaching_null(data):
    dataset, new, old = data
    config = get_preset("default", seeds=len(SEEDS), max_epochs=1500)
    lower, upper = normalisation_limits(dataset, config)
    base = train_stages(old, config, lower, upper)
    blob = {"config": config.to_dict(), "normalisation": {"lower": list(lower), "upper": list(upper)},
            "seeds": SEEDS, "best_seed": SEEDS[0], "lexicon": old["lexicon"], "features": old["features"],
            "action_words": old["action_words"], "object_words": old["object_words"],
            "joint_names": dataset["joint_names"], "stages": [{"w_in": r.w_in, "w_out": r.w_out} for r in base]}
    grown = grow.grow_checkpoint(blob, dataset)
    assert [g["word"] for g in grown["extra"]["grown"]] == ["PAINT", "SCRAWL", "BRUSH", "CRAYON"]
    json.dumps(grown["extra"])
    w3 = (grown["stages"][-1]["w_in"], grown["stages"][-1]["w_out"])
    r = grow.teach(*w3, dataset, new, config, lower, upper)
    S = len(SEEDS)
    seqs_new = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] in new]
    before = trials(as_run(blob, [w3] * 3, dataset), 3, seqs_new)
    for k, condition in enumerate(("without_rehearsal", "with_rehearsal")):
        w = (r.w_in[k * S:(k + 1) * S], r.w_out[k * S:(k + 1) * S])
        after = trials(as_run(blob, [w] * 3, dataset), 3, seqs_new)
        assert np.all(after > before) and after.mean() >= 0.75, (condition, before, after)
