"""Words learned later: a stage IV adds new words to a trained network.

    python -m grounding_lab.stage4 --data data/dataset_v1.json --out DIR [--quick]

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

Per seed: accuracy (closed loop, nearest own target among its class and among all targets,
measures.accuracy) on the new commands and on the old ones, before and after stage IV;
forgetting = old accuracy of base - old accuracy after stage IV. Paired Wilcoxon tests over
seeds (stats.paired_test) compare the conditions.
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch

from . import checkpoint, measures, stats
from .config import get_preset
from .data import DatasetError, load_dataset, normalisation_limits, stage_sequences
from .evaluate import Run
from .patterns import build_patterns
from .stages import train_stages
from .trainer import seed_list, train_networks

QUICK = {"seeds": 3, "max_epochs": 300}


def new_actions(dataset):
    """The last action of each class (iterative, non-iterative) in lexicon order."""
    actions = dataset["lexicon"]["actions"]
    return [[a["name"] for a in actions if a["iterative"] == it][-1] for it in (True, False)]


def split_dataset(dataset, new):
    old = dict(dataset, sequences=[s for s in dataset["sequences"] if s["action"] not in new])
    return old


def trials(run, stage, seqs):
    _, s, _, _ = measures.accuracy(run, stage, seqs)
    return (s["correct_all"] & s["correct_class"]).mean(1)


def as_run(blob_base, stages, dataset):
    return Run(None, blob=dict(blob_base, stages=[{"w_in": w.double(), "w_out": v.double()} for w, v in stages]),
               dataset=dataset)


def run_all(data_path, out, quick=False, scratch_checkpoint=None, log=print):
    from .generalisation import pin_fused_libraries
    pin_fused_libraries()
    dataset = load_dataset(data_path)
    config = get_preset("default", data_path=str(data_path), **(QUICK if quick else {}))
    lower, upper = normalisation_limits(dataset, config)        # the whole data set's, for every condition
    new = new_actions(dataset)
    old_data = split_dataset(dataset, new)
    t0 = time.perf_counter()
    base = train_stages(old_data, config, lower, upper)
    t_base = time.perf_counter() - t0
    log(f"base (old words only): {config.seeds} seeds in {t_base:.0f} s")
    blob = {"config": config.to_dict(), "normalisation": {"lower": list(map(float, lower)),
                                                          "upper": list(map(float, upper))},
            "seeds": seed_list(config), "best_seed": seed_list(config)[0]}
    w3 = (base[-1].w_in, base[-1].w_out)
    seqs_new = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] in new]
    seqs_old = [s for s in stage_sequences(dataset, (2, 3)) if s["action"] not in new]
    iv_sets = {"without_rehearsal": [s for s in stage_sequences(dataset, (1, 2, 3)) if s["action"] in new],
               "with_rehearsal": [s for s in stage_sequences(dataset, (1, 2, 3)) if s["action"] in new] + seqs_old}
    # both stage IV conditions in one fused batch (one pattern group each)
    t = time.perf_counter()
    groups = [build_patterns(dataset, iv_sets[k], config, lower, upper) for k in iv_sets]
    S = config.seeds
    r = train_networks(w3[0].repeat(2, 1, 1), w3[1].repeat(2, 1, 1), groups, np.repeat([0, 1], S), config)
    t_iv = time.perf_counter() - t
    log(f"stage IV (both conditions): {2 * S} networks in {t_iv:.0f} s")
    st = lambda res: (res.w_in, res.w_out)
    base_run = as_run(blob, [st(x) for x in base], dataset)
    runs = {"base": base_run}
    for i, k in enumerate(iv_sets):
        rows = slice(i * S, (i + 1) * S)
        runs[k] = as_run(blob, [st(base[0]), st(base[1]), (r.w_in[rows], r.w_out[rows])], dataset)
    if scratch_checkpoint and Path(scratch_checkpoint).is_file():
        runs["from_scratch"] = Run(None, blob=checkpoint.read(scratch_checkpoint, dataset["lexicon"]), dataset=dataset)
        t_scratch = None
    else:
        t = time.perf_counter()
        full = train_stages(dataset, config, lower, upper)
        t_scratch = time.perf_counter() - t
        runs["from_scratch"] = as_run(blob, [st(x) for x in full], dataset)
    per = {}
    for name, run in runs.items():
        per[f"{name}_new"] = trials(run, 3, seqs_new)
        per[f"{name}_old"] = trials(run, 3, seqs_old)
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
    return {"data": str(data_path), "config": config.to_dict(), "new_actions": new,
            "new_words": sorted({w for s in seqs_new for w in (s["action_word"], s["object_word"])
                                 if w not in {x for o in seqs_old for x in (o["action_word"], o["object_word"])}}),
            "stage_IV_sets": {k: len(v) for k, v in iv_sets.items()},
            "stage_IV_converged": {k: int(r.converged[i * S:(i + 1) * S].sum()) for i, k in enumerate(iv_sets)},
            "stage_IV_epochs_median": {k: float(np.median(r.epochs[i * S:(i + 1) * S])) for i, k in enumerate(iv_sets)},
            "seconds": {"base": t_base, "stage_IV": t_iv, "from_scratch": t_scratch},
            "from_scratch_source": str(scratch_checkpoint) if t_scratch is None else "trained here",
            "intervals": {k: stats.t_interval(v) for k, v in per.items()},
            "per_seed": {k: np.round(v, 6).tolist() for k, v in per.items()}, "tests": tests}


def main(argv=None):
    p = argparse.ArgumentParser(description="Stage IV: new words added to a trained network, with and without "
                                "rehearsal, against training from scratch -> OUT/stage4.json")
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help="CI size: 3 seeds, 300 epochs")
    p.add_argument("--scratch", help="checkpoint of the ordinary training with the same config and seeds "
                   "(reused as the from-scratch baseline instead of training it again)")
    a = p.parse_args(argv)
    torch.set_flush_denormal(True)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", flush=True)
    try:
        r = run_all(a.data, a.out, a.quick, a.scratch, log)
    except (DatasetError, checkpoint.CheckpointError) as e:
        p.exit(2, f"{p.prog}: {e}\n")
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "stage4.json").write_text(json.dumps(r, indent=1))
    i = r["intervals"]
    log(f"new words: without rehearsal {i['without_rehearsal_new']['mean']:.3f}, "
        f"with {i['with_rehearsal_new']['mean']:.3f}, "
        f"scratch {i['from_scratch_new']['mean']:.3f}; old: base {i['base_old']['mean']:.3f}, without "
        f"{i['without_rehearsal_old']['mean']:.3f}, with {i['with_rehearsal_old']['mean']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
