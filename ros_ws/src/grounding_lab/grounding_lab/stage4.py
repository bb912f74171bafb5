"""Words learned later: a stage IV adds new words to a trained network, for any model family.

    python -m grounding_lab.stage4 --data data/dataset_v1.json --out DIR [--model NAME] [--quick]

The new words are those of the last action of each class in lexicon order (in the paper's
lexicon PAINT with BRUSH and SCRAWL with CRAYON) -- their basic action word and tool name;
the abstract words are old, so "USE BRUSH" is a new command built from an old word.
The layout is the whole lexicon's from the start (the new words' input units are silent
until stage IV), and every network uses the whole data set's joint normalisation, so the
conditions differ only in what they were trained on:

- base: stages I-III on the old actions only;
- stage IV without rehearsal: from base, the new actions' stage I, II and III sequences only;
- stage IV with rehearsal: from base, the new ones plus every old stage II and III sequence;
- from scratch: stages I-III on everything (the ordinary training, same seeds).

Every family goes through the model interface (models.train_stages, models.train_stage4) and is
scored by the held-out evaluation's Scorer (compose.Scorer: closed loop, nearest own target among
its class and among all targets). Per seed: accuracy on the new commands and on the old ones,
before and after stage IV; forgetting = old accuracy of base - old accuracy after stage IV.
Paired Wilcoxon tests over seeds (stats.paired_test) compare the conditions. The reference
model writes OUT/stage4.json, any other OUT/stage4_<label>.json (compose.label).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from . import checkpoint, models, stats
from .config import get_preset
from .data import DatasetError, load_dataset, normalisation_limits, stage_sequences
from .patterns import build_patterns
from .trainer import seed_list

QUICK = {"seeds": 3, "max_epochs": 300}


def new_actions(dataset):
    """The last action of each class (iterative, non-iterative) in lexicon order."""
    actions = dataset["lexicon"]["actions"]
    return [[a["name"] for a in actions if a["iterative"] == it][-1] for it in (True, False)]


def split_dataset(dataset, new):
    old = dict(dataset, sequences=[s for s in dataset["sequences"] if s["action"] not in new])
    return old


def out_name(label):
    return "stage4.json" if label == models.REFERENCE else f"stage4_{label}.json"


def scratch_params(path, name, mc, dataset, config):
    """Every seed's parameters after stage III of a saved ordinary training of this model and these
    seeds, or None when the file is absent or holds another model or other seeds (then it is
    trained here)."""
    if not path or not Path(path).is_file():
        return None
    blob = checkpoint.read(path, dataset["lexicon"])
    same = checkpoint.model_of(blob) == (name, mc) and list(blob["seeds"]) == seed_list(config)
    return checkpoint.stage_params(blob, 3) if same else None


def run_all(data_path, out, quick=False, scratch_checkpoint=None, log=print, model=None, model_config=None,
            seeds=None, max_epochs=None):
    from . import compose
    from .generalisation import pin_fused_libraries
    pin_fused_libraries()
    name = model or models.REFERENCE
    dataset = load_dataset(data_path)
    sizes = dict(QUICK) if quick else {}
    sizes.update({k: v for k, v in (("seeds", seeds), ("max_epochs", max_epochs)) if v is not None})
    config = get_preset("default", data_path=str(data_path), **sizes)
    mc = models.model_config(name, model_config, config)
    config = models.config_for(config, mc)
    fam = models.get(name)
    lower, upper = normalisation_limits(dataset, config)        # the whole data set's, for every condition
    new = new_actions(dataset)
    old_data = split_dataset(dataset, new)
    t0 = time.perf_counter()
    base = fam.train_stages(old_data, config, mc, lower, upper)
    t_base = time.perf_counter() - t0
    log(f"{compose.label(name, mc)} base (old words only): {config.seeds} seeds in {t_base:.0f} s")
    seqs_new = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] in new]
    seqs_old = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] not in new]
    iv_sets = {"without_rehearsal": [s for s in stage_sequences(dataset, (1, 2, 3)) if s["action"] in new],
               "with_rehearsal": [s for s in stage_sequences(dataset, (1, 2, 3)) if s["action"] in new] + seqs_old}
    # both stage IV conditions in one batch (one pattern group each)
    t = time.perf_counter()
    groups = [build_patterns(dataset, iv_sets[k], config, lower, upper) for k in iv_sets]
    S = config.seeds
    r = models.train_stage4(name, models.repeat(base[-1].params, 2), dataset, groups, np.repeat([0, 1], S), config,
                            mc, lower, upper)
    t_iv = time.perf_counter() - t
    log(f"stage IV (both conditions): {2 * S} networks in {t_iv:.0f} s")
    after = {"base": base[-1].params}
    for i, k in enumerate(iv_sets):
        after[k] = models.select(r.params, slice(i * S, (i + 1) * S))
    after["from_scratch"], t_scratch = scratch_params(scratch_checkpoint, name, mc, dataset, config), None
    if after["from_scratch"] is None:
        t = time.perf_counter()
        after["from_scratch"] = fam.train_stages(dataset, config, mc, lower, upper)[-1].params
        t_scratch = time.perf_counter() - t
    scorer = compose.Scorer(dataset, config, lower, upper)
    trials = lambda params, seqs: scorer.trials(name, params, seqs, mc)["command"].mean(1)
    per = {}
    for cond, params in after.items():
        per[f"{cond}_new"] = trials(params, seqs_new)
        per[f"{cond}_old"] = trials(params, seqs_old)
    for k in iv_sets:
        per[f"{k}_forgetting"] = per["base_old"] - per[f"{k}_old"]
    tests = {
        "new_with_vs_without_rehearsal": stats.paired_test(per["with_rehearsal_new"], per["without_rehearsal_new"]),
        "old_with_vs_without_rehearsal": stats.paired_test(per["with_rehearsal_old"], per["without_rehearsal_old"]),
        "forgetting_without_rehearsal": stats.paired_test(per["base_old"], per["without_rehearsal_old"]),
        "forgetting_with_rehearsal": stats.paired_test(per["base_old"], per["with_rehearsal_old"]),
        "new_without_rehearsal_vs_base": stats.paired_test(per["without_rehearsal_new"], per["base_new"]),
        "new_with_rehearsal_vs_base": stats.paired_test(per["with_rehearsal_new"], per["base_new"]),
        "new_with_rehearsal_vs_scratch": stats.paired_test(per["with_rehearsal_new"], per["from_scratch_new"]),
        "old_with_rehearsal_vs_scratch": stats.paired_test(per["with_rehearsal_old"], per["from_scratch_old"])}
    return {"model": name, "label": compose.label(name, mc), "model_config": mc,
            "n_params": models.n_params(base[0].params), "data": str(data_path), "config": config.to_dict(),
            "new_actions": new,
            "new_words": sorted({w for s in seqs_new for w in (s["action_word"], s["object_word"])
                                 if w not in {x for o in seqs_old for x in (o["action_word"], o["object_word"])}}),
            "stage_IV_sets": {k: len(v) for k, v in iv_sets.items()},
            "stage_IV_converged": {k: int(np.asarray(r.converged)[i * S:(i + 1) * S].sum())
                                   for i, k in enumerate(iv_sets)},
            "stage_IV_epochs_median": {k: float(np.median(np.asarray(r.epochs)[i * S:(i + 1) * S]))
                                       for i, k in enumerate(iv_sets)},
            "seconds": {"base": t_base, "stage_IV": t_iv, "from_scratch": t_scratch},
            "from_scratch_source": str(scratch_checkpoint) if t_scratch is None else "trained here",
            "max_epochs": config.max_epochs,
            "intervals": {k: stats.t_interval(v) for k, v in per.items()},
            "per_seed": {k: np.round(v, 6).tolist() for k, v in per.items()}, "tests": tests}


def main(argv=None):
    p = argparse.ArgumentParser(description="Stage IV: new words added to a trained network, with and without "
                                "rehearsal, against training from scratch -> OUT/stage4.json (OUT/stage4_<label>.json "
                                "for a model other than the reference)")
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--out", required=True)
    p.add_argument("--model", default=None, help=f"model family ({', '.join(models.FAMILIES)}; default "
                   f"{models.REFERENCE}); NAME:KEY=VALUE sets one of its own settings")
    p.add_argument("--seeds", type=int, help="seeds (default: the preset's 25)")
    p.add_argument("--max-epochs", type=int, help="every stage's cap (default: the preset's 10,000)")
    p.add_argument("--quick", action="store_true", help="CI size: 3 seeds, 300 epochs")
    p.add_argument("--scratch", help="checkpoint of the ordinary training with the same config and seeds "
                   "(reused as the from-scratch baseline instead of training it again, if it is of this model)")
    a = p.parse_args(argv)
    from .compose import parse_model
    try:
        name, overrides = parse_model(a.model or models.REFERENCE)
        models.model_config(name, overrides)      # an unknown setting is refused here, before any training
    except ValueError as e:
        p.error(f"--model: {e}")
    for flag, v in (("--seeds", a.seeds), ("--max-epochs", a.max_epochs)):
        if v is not None and v < 1:
            p.error(f"{flag} takes a whole number above 0, not {v}")
    torch.set_flush_denormal(True)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", flush=True)
    try:
        r = run_all(a.data, a.out, a.quick, a.scratch, log, name, overrides, a.seeds, a.max_epochs)
    except (DatasetError, checkpoint.CheckpointError) as e:
        p.exit(2, f"{p.prog}: {e}\n")
    Path(a.out).mkdir(parents=True, exist_ok=True)
    path = Path(a.out) / out_name(r["label"])
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(r, indent=1))
    tmp.replace(path)
    i = r["intervals"]
    log(f"{r['label']} new words: without rehearsal {i['without_rehearsal_new']['mean']:.3f}, "
        f"with {i['with_rehearsal_new']['mean']:.3f}, "
        f"scratch {i['from_scratch_new']['mean']:.3f}; old: base {i['base_old']['mean']:.3f}, without "
        f"{i['without_rehearsal_old']['mean']:.3f}, with {i['with_rehearsal_old']['mean']:.3f} -> {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
