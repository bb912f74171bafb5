"""The network grows: a new word adds input and output units to a trained Jordan net.

    python -m grounding_lab.grow_network --data data/dataset_v1.json --out DIR [--quick]

A word is one input unit and one output unit of its group (data.Layout): an action word or an
abstract word in the action-word group, an object (tool) word in the object-word group. The
vision features and the joints have fixed widths and never grow. Nothing is reserved in advance:
the grown layout is the old one with exactly the new word's two units added, and every old
weight is copied unchanged (moved to its unit's new position, never altered).

Where a new unit goes (`add_word`): an action word after the last basic action word, an
abstract word after the last abstract word, an object word after the last object word, the
order the lexicon's data set has (actions + abstract words, then tools: data.check_words).
`grow_checkpoint` grows a checkpoint's every stage to the layout of a data set whose lexicon
holds the network's words and more (the new units where that data set puts them).

Initialisation of the new units (`grow_weights`), and why:

- the new word's input weights (its row of W_in, one per hidden unit) are drawn from
  U[-init_range, init_range], the paper's initialisation of every weight (0.1), from a torch
  generator seeded by the network's seed and the word's name (INPUT_SEED, `input_row`): the
  same numbers for a word whether it grows alone or among others, and whatever else the
  network holds. On every old command the word's input unit is 0, so these weights add
  exactly 0 to the hidden units: old commands are not moved by them. Heard, the word starts
  as every trained word once started, a small random push, and its gradient (input x hidden
  error) is not zero from the first epoch;
- the new word's output unit has zero weights from the hidden units and its bias at
  logit(OFF_OUTPUT) (OFF_OUTPUT = 0.01): "off", the target every old command gives a word it
  does not name (0). Outputs feed nothing back but the joints, so the unit moves no other
  output; its zero incoming weights send no error back into the hidden units until they have
  grown, so at first the hidden units learn only from the outputs they already had; and off,
  not 0.5, its squared error on every old sequence that rehearsal trains is 1e-4 a step, not
  0.25, so the stopping rule is not held up by a unit that is already right where it is off.

So the grown network's outputs on old commands are the old network's: exactly the same sums
with zeros added. The product of a wider matrix may be summed in another order, so the test
(tests/grounding_lab/test_grow_network.py) holds them equal to 1e-12 in float64
and the copied weights bit for bit.

Then the grown network learns stage IV with the project's trainer (trainer.train_networks,
the fused engine where it is built): the new words' stage I-III sequences, with rehearsal
plus every old stage II and III sequence, or without (the null). The measurement (`measure`,
the command above) does what stage4.py does, on a base network whose layout never held the
new words: base networks are trained (stages I-III) on a data set with the new actions and
their words removed from the lexicon (`without_actions`), grown to the whole lexicon, then
taught. The before-teaching null is the grown network before stage IV (the base network,
asked a command with the new words). Every network uses the whole data set's joint
normalisation (as stage4.py): the normalisation is not grown, so a movement outside the
range the network was trained with could not be taught this way.
"""
import argparse
import hashlib
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from . import stats
from .config import get_preset
from .data import DatasetError, Layout, load_dataset, normalisation_limits, stage_sequences
from .patterns import build_patterns

KINDS = ("action", "object", "abstract")
OFF_OUTPUT = 0.01          # a new output unit's value before it learns: its target on every old command is 0
INPUT_SEED = 290_001       # with the network's seed and the word: the new input weights' generator
QUICK = {"seeds": 3, "max_epochs": 300}


# ---- the layout: which units a network has, by name -------------------------------------------

def input_units(layout):
    """Every row of W_in by name: (group, word or index), bias last (data.Layout's order)."""
    return ([("action", w) for w in layout.action_words] + [("joints", j) for j in range(layout.n_joint)]
            + [("object", w) for w in layout.object_words] + [("features", f) for f in range(layout.n_feature)]
            + [("state", j) for j in range(layout.n_joint)] + [("bias",)])


def output_units(layout):
    """Every column of W_out by name (data.Layout's output order)."""
    return ([("action", w) for w in layout.action_words] + [("object", w) for w in layout.object_words]
            + [("joints", j) for j in range(layout.n_joint)] + [("features", f) for f in range(layout.n_feature)])


def _word_kind(layout, word, abstract_words):
    if word in layout.object_words:
        return "object word"
    if word in layout.action_words:
        return "abstract word" if word in abstract_words else "action word"
    return None


def add_word(layout, word, kind, abstract_words=()):
    """The layout with one new word's units: an action word after the last basic action word,
    an abstract word after the last abstract word, an object word after the last object word.
    abstract_words: which of layout.action_words are abstract (the lexicon's). ValueError for a
    word the network already has, of any kind, or a kind not in KINDS."""
    if kind not in KINDS:
        raise ValueError(f"a new word is one of {', '.join(KINDS)}, not {kind!r}")
    name = str(word).strip().upper()
    if not name or not name.replace("_", "").isalnum():
        raise ValueError(f"a new word is letters and digits, not {word!r}")
    taken = _word_kind(layout, name, abstract_words)
    if taken:
        raise ValueError(f"{name!r} is already in the lexicon (an {taken}): a new word needs a new name")
    words = list(layout.action_words)
    if kind == "object":
        return Layout(layout.action_words, layout.object_words + (name,), layout.n_feature, layout.n_joint)
    if kind == "abstract":
        words.append(name)
    else:
        basic = [i for i, w in enumerate(words) if w not in abstract_words]
        words.insert(basic[-1] + 1 if basic else 0, name)
    return Layout(tuple(words), layout.object_words, layout.n_feature, layout.n_joint)


def new_units(old, new):
    """(new input rows, new output columns) of layout `new` that `old` lacks, by name. ValueError
    unless `new` keeps every unit of `old` and adds only words."""
    if (old.n_feature, old.n_joint) != (new.n_feature, new.n_joint):
        raise ValueError(f"growth adds words only: {old.n_feature} features and {old.n_joint} joints "
                         f"cannot become {new.n_feature} and {new.n_joint}")
    lost = [w for w in old.action_words if w not in new.action_words] + \
           [w for w in old.object_words if w not in new.object_words]
    if lost:
        raise ValueError(f"growth only adds: the new layout lacks the network's word(s) {', '.join(lost)}")
    old_in, old_out = set(input_units(old)), set(output_units(old))
    return ([i for i, u in enumerate(input_units(new)) if u not in old_in],
            [i for i, u in enumerate(output_units(new)) if u not in old_out])


def unit_map(old, new):
    """(rows, cols): for every input row and output column of `old`, in order, its index in `new`."""
    rows = {u: i for i, u in enumerate(input_units(new))}
    cols = {u: i for i, u in enumerate(output_units(new))}
    return [rows[u] for u in input_units(old)], [cols[u] for u in output_units(old)]


# ---- the weights ----------------------------------------------------------------------------------

def input_row(seed, word, hidden, init_range, dtype=torch.float64):
    """A new word's input weights for network `seed`: U[-init_range, init_range], from a generator
    seeded by INPUT_SEED, the seed and the word (the same whatever else grows with it)."""
    key = int.from_bytes(hashlib.sha256(f"{INPUT_SEED}:{int(seed)}:{word}".encode()).digest()[:8], "little")
    g = torch.Generator().manual_seed(key & (2 ** 63 - 1))
    return ((torch.rand(hidden, generator=g, dtype=torch.float64) * 2 - 1) * init_range).to(dtype)


def grow_weights(w_in, w_out, old, new, seeds, init_range=0.1):
    """S networks' weights (S, old.n_in + 1, H), (S, H + 1, old.n_out) -> the same networks with
    `new`'s layout: every old weight copied to its unit's place, the new units initialised as the
    module says. seeds: the S networks' seeds (for the new input weights)."""
    old.check_weights(w_in.shape, w_out.shape)
    S, H = w_in.shape[0], w_in.shape[2]
    if len(seeds) != S:
        raise ValueError(f"{S} networks need {S} seeds, not {len(seeds)}")
    add_in, add_out = new_units(old, new)
    rows, cols = unit_map(old, new)
    g_in = torch.empty(S, new.n_in + 1, H, dtype=w_in.dtype)
    g_out = torch.zeros(S, H + 1, new.n_out, dtype=w_out.dtype)
    g_in[:, rows] = w_in
    g_out[:, :, cols] = w_out
    names_in = input_units(new)
    for r in add_in:
        g_in[:, r] = torch.stack([input_row(s, names_in[r][1], H, init_range, w_in.dtype) for s in seeds])
    g_out[:, H, add_out] = math.log(OFF_OUTPUT / (1 - OFF_OUTPUT))
    return g_in, g_out


def grow_word(w_in, w_out, layout, word, kind, seeds, abstract_words=(), init_range=0.1):
    """One new word: (w_in, w_out, layout) grown by its two units (add_word, grow_weights)."""
    new = add_word(layout, word, kind, abstract_words)
    return (*grow_weights(w_in, w_out, layout, new, seeds, init_range), new)


def growth_refusal(blob):
    """Why this checkpoint cannot grow (None when it can): growth adds units to a Jordan net's
    W_in and W_out; another model family's parameters have no such rows here."""
    from .checkpoint import model_of
    if all("w_in" in st for st in blob["stages"]):
        return None
    return (f"only a Jordan net grows, not a {model_of(blob)[0]} model: teach words to a "
            "jordan checkpoint (the graph's default model)")


def grow_checkpoint(blob, dataset):
    """A checkpoint's dict (checkpoint.read) grown to the layout of `dataset`, whose lexicon holds
    the network's words and at least one more: every stage's weights grown (grow_weights), the
    words, features and lexicon the data set's, extra["grown"] the words added. ValueError when
    the data set drops a word of the network or adds none."""
    old, new = Layout.of(blob), Layout.of(dataset)
    add_in, _ = new_units(old, new)
    if not add_in:
        raise ValueError("every word of the data set's lexicon is already in the network: nothing to grow")
    config = blob["config"]
    stages = []
    refused = growth_refusal(blob)
    if refused:
        raise ValueError(refused)
    for st in blob["stages"]:
        w_in, w_out = grow_weights(st["w_in"], st["w_out"], old, new, blob["seeds"], config["init_range"])
        stages.append(dict(st, w_in=w_in, w_out=w_out))
    names = input_units(new)
    abstract = set(dataset["lexicon"]["abstract_words"])
    grown = [{"word": names[r][1], "kind": "object" if names[r][0] == "object" else
              ("abstract" if names[r][1] in abstract else "action")} for r in add_in]
    out = dict(blob, stages=stages, lexicon=dataset["lexicon"], action_words=list(dataset["action_words"]),
               object_words=list(dataset["object_words"]), features=dict(dataset["features"]),
               extra=dict(blob.get("extra") or {}, grown=list((blob.get("extra") or {}).get("grown", [])) + grown))
    if "lexicon_sha256" in blob:
        from icub_sim.lexicon import lexicon_digest
        out["lexicon_sha256"] = lexicon_digest(dataset["lexicon"])
    return out


# ---- the data: a lexicon without some actions ---------------------------------------------------

def without_actions(dataset, actions):
    """The data set as it would be had the lexicon never held `actions`: their sequences gone,
    and every word only they used (their action words, tools no other action uses, abstract
    words no other action grounds) gone from the lexicon and the layout."""
    lex = dataset["lexicon"]
    keep = [a for a in lex["actions"] if a["name"] not in actions]
    tools = [t for t in lex["tools"] if any(a["tool"] == t["name"] for a in keep)]
    abstract = [w for w in lex["abstract_words"] if any(a["abstract"] == w for a in keep)]
    lexicon = dict(lex, actions=keep, tools=tools, abstract_words=abstract)
    words = {a["name"] for a in keep} | set(abstract)
    names = {t["name"] for t in tools}
    seqs = [s for s in dataset["sequences"] if s["action"] not in actions and s["tool"] in names
            and s["action_word"] in words | {None} and s["object_word"] in names | {None}]
    out = dict(dataset, lexicon=lexicon, sequences=seqs, action_words=[a["name"] for a in keep] + abstract,
               object_words=[t["name"] for t in tools], features={k: v for k, v in dataset["features"].items()
                                                                  if k in names})
    if "lexicon_sha256" in dataset:
        from icub_sim.lexicon import lexicon_digest
        out["lexicon_sha256"] = lexicon_digest(lexicon)
    return out


def stage_iv_sets(dataset, new):
    """Stage IV's sequences (stage4.py's): the new actions' stage I-III sequences, without
    rehearsal; with rehearsal, plus every old stage II and III sequence."""
    taught = [s for s in stage_sequences(dataset, (1, 2, 3)) if s["action"] in new]
    old = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] not in new]
    return {"without_rehearsal": taught, "with_rehearsal": taught + old}


def teach(w_in, w_out, dataset, new, config, lower, upper, conditions=("without_rehearsal", "with_rehearsal")):
    """Stage IV of S grown networks (the layout of `dataset`) under each condition, in one call of
    the trainer (trainer.train_networks: one pattern group per condition, the fused engine where
    it is built). Returns the StageResult, rows condition-major (condition k: rows k*S..)."""
    from .trainer import train_networks
    sets = stage_iv_sets(dataset, new)
    groups = [build_patterns(dataset, sets[c], config, lower, upper) for c in conditions]
    S, K = w_in.shape[0], len(conditions)
    dtype = getattr(torch, config.dtype)
    return train_networks(w_in.to(dtype).repeat(K, 1, 1), w_out.to(dtype).repeat(K, 1, 1), groups,
                          np.repeat(np.arange(K), S), config)


# ---- the measurement ----------------------------------------------------------------------------

def old_output_change(base, grown, old_data, dataset, config, lower, upper):
    """Max |grown - base| over every old output, step, seed and old stage II/III command, closed
    loop, float64: what growth moved (0 up to the summation order)."""
    from .scoring import run
    seqs = stage_sequences(old_data, (2, 3))
    c64 = replace(config, dtype="float64")
    p_old = build_patterns(old_data, seqs, c64, lower, upper)
    p_new = build_patterns(dataset, seqs, c64, lower, upper)
    y0 = run(base[0].double(), base[1].double(), p_old, True).outputs
    y1 = run(grown[0].double(), grown[1].double(), p_new, True).outputs
    _, cols = unit_map(p_old.layout, p_new.layout)
    return float((y1[..., cols] - y0).abs().max())


def trials(run, stage, seqs):
    """(S,) share of these commands right closed loop (measures.accuracy's rule) after `stage`."""
    from . import measures
    _, s, _, _ = measures.accuracy(run, stage, seqs)
    return (s["correct_all"] & s["correct_class"]).mean(1)


def as_run(blob_base, stages, dataset):
    """An evaluate.Run of Jordan weights [(w_in, w_out)] per stage, under blob_base's config."""
    from .evaluate import Run
    return Run(None, blob=dict(blob_base, stages=[{"w_in": w.double(), "w_out": v.double()} for w, v in stages]),
               dataset=dataset)


def measure(data_path, quick=False, seeds=None, max_epochs=None, log=print):
    from .generalisation import pin_fused_libraries
    from .stage4 import new_actions
    from .stages import train_stages
    from .trainer import seed_list
    pin_fused_libraries()
    dataset = load_dataset(data_path)
    size = dict(QUICK if quick else {})
    size.update({k: v for k, v in (("seeds", seeds), ("max_epochs", max_epochs)) if v})
    config = get_preset("default", data_path=str(data_path), **size)
    lower, upper = normalisation_limits(dataset, config)
    new = new_actions(dataset)
    old_data = without_actions(dataset, new)
    t0 = time.perf_counter()
    base = train_stages(old_data, config, lower, upper)
    t_base = time.perf_counter() - t0
    log(f"base (layout without {', '.join(new)} and their words): {config.seeds} seeds in {t_base:.0f} s")
    blob = {"config": config.to_dict(), "normalisation": {"lower": list(map(float, lower)),
                                                          "upper": list(map(float, upper))},
            "seeds": seed_list(config), "best_seed": seed_list(config)[0], "lexicon": old_data["lexicon"],
            "action_words": old_data["action_words"], "object_words": old_data["object_words"],
            "features": old_data["features"], "joint_names": dataset["joint_names"],
            "stages": [{"w_in": r.w_in, "w_out": r.w_out} for r in base]}
    grown = grow_checkpoint(blob, dataset)
    g3 = (grown["stages"][-1]["w_in"], grown["stages"][-1]["w_out"])
    change = old_output_change((base[-1].w_in, base[-1].w_out), g3, old_data, dataset, config, lower, upper)
    t = time.perf_counter()
    r = teach(*g3, dataset, new, config, lower, upper)
    t_iv = time.perf_counter() - t
    S = config.seeds
    log(f"stage IV on the grown networks (both conditions): {2 * S} networks in {t_iv:.0f} s")
    sets = stage_iv_sets(dataset, new)
    seqs_new = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] in new]
    seqs_old = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] not in new]
    run_of = lambda w: as_run(blob, [w, w, w], dataset)
    runs = {"before_teaching": run_of(g3)}
    conditions = ("without_rehearsal", "with_rehearsal")
    for i, k in enumerate(conditions):
        rows = slice(i * S, (i + 1) * S)
        runs[k] = run_of((r.w_in[rows], r.w_out[rows]))
    per = {}
    for name, run in runs.items():
        per[f"{name}_new"] = trials(run, 3, seqs_new)
        per[f"{name}_old"] = trials(run, 3, seqs_old)
    for k in conditions:
        per[f"{k}_forgetting"] = per["before_teaching_old"] - per[f"{k}_old"]
    tests = {
        "new_with_rehearsal_vs_before": stats.paired_test(per["with_rehearsal_new"], per["before_teaching_new"]),
        "new_without_rehearsal_vs_before": stats.paired_test(per["without_rehearsal_new"],
                                                             per["before_teaching_new"]),
        "forgetting_with_rehearsal": stats.paired_test(per["before_teaching_old"], per["with_rehearsal_old"]),
        "forgetting_without_rehearsal": stats.paired_test(per["before_teaching_old"], per["without_rehearsal_old"]),
        "old_with_vs_without_rehearsal": stats.paired_test(per["with_rehearsal_old"], per["without_rehearsal_old"]),
        "new_with_vs_without_rehearsal": stats.paired_test(per["with_rehearsal_new"], per["without_rehearsal_new"])}
    lay_old, lay_new = Layout.of(old_data), Layout.of(dataset)
    return {"data": str(data_path), "seeds": S, "max_epochs_per_stage": config.max_epochs, "preset": config.preset,
            "new_actions": new, "grown": grown["extra"]["grown"],
            "layout": {"base": [lay_old.n_in, lay_old.n_out], "grown": [lay_new.n_in, lay_new.n_out]},
            "old_output_max_change": change, "stage_IV_sets": {k: len(v) for k, v in sets.items()},
            "stage_IV_converged": {k: int(r.converged[i * S:(i + 1) * S].sum()) for i, k in enumerate(conditions)},
            "stage_IV_epochs_median": {k: float(np.median(r.epochs[i * S:(i + 1) * S]))
                                       for i, k in enumerate(conditions)},
            "seconds": {"base": round(t_base, 1), "stage_IV": round(t_iv, 1)},
            "means": {k: round(float(v.mean()), 6) for k, v in per.items()},
            "intervals": {k: stats.t_interval(v) for k, v in per.items()},
            "per_seed": {k: np.round(v, 6).tolist() for k, v in per.items()}, "tests": tests}


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m grounding_lab.grow_network",
                                description="Base networks trained without stage IV's new words grow units for "
                                "them and learn them (stage IV, with and without rehearsal): one JSON line, "
                                "also OUT/grow_network.json")
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help=f"CI size: {QUICK['seeds']} seeds, "
                   f"{QUICK['max_epochs']} epochs per stage")
    p.add_argument("--seeds", type=int, help="seeds (default: the preset's, 25)")
    p.add_argument("--max-epochs", type=int, help="epochs per stage at most (default: the preset's)")
    a = p.parse_args(argv)
    torch.set_flush_denormal(True)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", file=sys.stderr, flush=True)
    try:
        r = measure(a.data, a.quick, a.seeds, a.max_epochs, log)
    except (DatasetError, ValueError) as e:
        p.exit(2, f"{p.prog}: {e}\n")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "grow_network.json").write_text(json.dumps(r, indent=1))
    print(json.dumps(r), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
