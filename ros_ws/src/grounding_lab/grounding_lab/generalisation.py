"""Held-out commands: do the abstract words generalise to a tool whose
abstract command was never heard?

    python -m grounding_lab.generalisation --data data/dataset_v1.json --out DIR [--quick]

One full run (stages I-III, all commands) is trained first; it gives the shared stage I and
II weights and the in-sample reference. Each split is a list of folds; a fold's networks
(every seed) start from the full run's stage II weights (or stage I, when the fold holds out
a stage II command) and train stage III without the fold's commands. All folds and seeds of
a split train as one fused batch (trainer.train_networks, one pattern group per fold).

Splits, all derived from the dataset's lexicon (nothing here knows its size):
- loo: leave one abstract command (stage III) out, one fold per command;
- tool_pairs: every abstract command of two tools out, tools paired in lexicon order;
- basic_pairs: one basic command (stage II) out, only where both its words are still heard
  in another training command; a lexicon in which no such command exists gets the split
  reported as not applicable, with the reason.

Per seed, a held-out figure is the share of the split's held-out trials (over all folds)
whose closed-loop movement is nearest its own target (among its class and among all
targets: measures.accuracy, the report's own measure). It is compared, paired over seeds,
with the stage-II-only null (the same networks before they heard any abstract word) and with
the vision-only and language-only ablations of the same held-out networks (stats.py).
"""
import argparse
import json
import re
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import torch

from . import checkpoint, measures, stats
from .config import Config, get_preset
from .data import DatasetError, load_dataset, normalisation_limits, stage_sequences
from .evaluate import Run
from .patterns import build_patterns
from .train import train_run
from .trainer import train_networks

QUICK = {"seeds": 3, "max_epochs": 300}


def pin_fused_libraries():
    """A long run keeps the fused trainer it first built for each layout: fused.library
    rebuilds whenever fused.cpp changes, and an edit of the source during an hour-long run
    must neither cost a rebuild per stage nor mix two builds in one result."""
    from . import fused
    if getattr(fused.library, "pinned", False):
        return
    built, first_build = {}, fused.library

    def library(layout=None, name=None, march=None):
        shape = None if layout is None else (layout.n_in, layout.n_out, layout.in_joints.start, layout.n_joint)
        key = (shape, fused.build_name(name), march)
        if key not in built:
            built[key] = first_build(layout, name, march)
        return built[key]
    library.pinned = True
    fused.library = library


def key(seq):
    return (seq["stage"], seq["action_word"], seq["object_word"])


def tools_in_order(dataset):
    return [t["name"] for t in dataset["lexicon"]["tools"]]


def basic_pair_folds(dataset):
    """Stage II commands whose action word and object word each occur in another stage II
    or III command: holding one out leaves both words heard. (reason, folds)."""
    heard = stage_sequences(dataset, (2, 3))
    folds = []
    for s in stage_sequences(dataset, (2,)):
        rest = [r for r in heard if key(r) != key(s)]
        if any(r["action_word"] == s["action_word"] for r in rest) and \
                any(r["object_word"] == s["object_word"] for r in rest):
            folds.append([key(s)])
    reason = None if folds else ("every basic action word is heard in one command only, so holding a basic "
                                 "command out would leave its word never heard: the lexicon allows no "
                                 "held-out basic pair")
    return reason, folds


SPLITS = ("loo", "tool_pairs", "basic_pairs")


def split_folds(dataset, split):
    """(reason it does not apply or None, [fold = list of held-out sequence keys])."""
    abstract = stage_sequences(dataset, (3,))
    if split == "loo":
        return None, [[key(s)] for s in abstract]
    if split == "tool_pairs":
        tools = tools_in_order(dataset)
        pairs = [tools[i:i + 2] for i in range(0, len(tools) - 1, 2)]
        return None, [[key(s) for s in abstract if s["tool"] in pair] for pair in pairs]
    if split == "basic_pairs":
        return basic_pair_folds(dataset)
    raise ValueError(f"unknown split {split!r}")


def fold_name(fold):
    return " + ".join(f"{a} {o}" for _, a, o in fold)


def train_folds(dataset, config, full, folds, lower, upper, max_epochs):
    """Stage III (and II, if a fold holds out a stage II command) for every fold x seed in
    one batch. Returns [(w_in, w_out) after II, after III] per fold, each (S, ., .)."""
    S = config.seeds
    first_stage = 2 if any(k[0] == 2 for fold in folds for k in fold) else 3
    start = full[first_stage - 2]
    w_in = start.w_in.repeat(len(folds), 1, 1)
    w_out = start.w_out.repeat(len(folds), 1, 1)
    group_of = np.repeat(np.arange(len(folds)), S)
    after = {}
    for stage in range(first_stage, 4):
        groups = []
        for fold in folds:
            held = set(fold)
            seqs = [s for s in stage_sequences(dataset, config.stage_sets[stage - 1]) if key(s) not in held]
            groups.append(build_patterns(dataset, seqs, config, lower, upper))
        r = train_networks(w_in, w_out, groups, group_of, config, max_epochs=max_epochs)
        w_in, w_out = r.w_in, r.w_out
        after[stage] = (w_in, w_out, r)
    if 2 not in after:
        st2 = full[1]
        after[2] = (st2.w_in.repeat(len(folds), 1, 1), st2.w_out.repeat(len(folds), 1, 1), None)
    out = []
    for f in range(len(folds)):
        rows = slice(f * S, (f + 1) * S)
        out.append({stage: (after[stage][0][rows], after[stage][1][rows]) for stage in (2, 3)})
    converged = int(after[3][2].converged.sum())
    return out, converged, int(after[3][2].epochs.sum())


def fold_run(base, weights):
    """An evaluate.Run whose stages are the fold's networks (stage I: the full run's)."""
    blob = base.blob
    stages = [blob["stages"][0]] + [{"w_in": weights[s][0].double(), "w_out": weights[s][1].double()}
                                    for s in (2, 3)]
    return Run(None, blob=dict(blob, stages=stages), dataset=base.dataset)


def held_out_sequences(dataset, fold):
    held = set(fold)
    return [s for s in stage_sequences(dataset, (2, 3)) if key(s) in held]


def trials(run, stage, seqs, silence=()):
    """(S, n) bool: each trial nearest its own target among its class and among all."""
    _, s, _, _ = measures.accuracy(run, stage, seqs, silence)
    return s["correct_all"] & s["correct_class"]


def evaluate_split(base, folds, fold_weights):
    """Per-seed figures over every held-out trial of the split."""
    cond = {"held_out": [], "held_out_vision_only": [], "held_out_language_only": [], "stage_II_only_null": [],
            "in_sample_reference": [], "trained_commands": []}
    per_fold = []
    for fold, weights in zip(folds, fold_weights):
        run = fold_run(base, weights)
        held = held_out_sequences(base.dataset, fold)
        kept = [s for s in stage_sequences(base.dataset, (2, 3)) if key(s) not in set(fold)]
        got = trials(run, 3, held)
        cond["held_out"].append(got)
        cond["held_out_vision_only"].append(trials(run, 3, held, ("words",)))
        cond["held_out_language_only"].append(trials(run, 3, held, ("features",)))
        # null: the same networks before stage III (they never heard an abstract word);
        # for a held-out stage II command, the fold's own stage II weights
        cond["stage_II_only_null"].append(trials(run, 2, held))
        cond["in_sample_reference"].append(trials(base, 3, held))
        cond["trained_commands"].append(trials(run, 3, kept))
        per_fold.append({"held_out": fold_name(fold), "accuracy": float(got.mean()),
                         "vision_only": float(cond["held_out_vision_only"][-1].mean())})
    out = combine({k: [x.tolist() for x in v] for k, v in cond.items()}, per_fold)
    return out


def combine(fold_trials, folds):
    """Per-seed figures, intervals, paired tests and verdict from every fold's (S, n) trial
    results ({condition: [per fold (S, n) lists]}): parts of one split run in several
    processes (--folds) combine into the same figures as one run."""
    per_seed = {k: np.concatenate([np.asarray(x, float) for x in v], axis=1).mean(1) for k, v in fold_trials.items()}
    out = {"per_seed": {k: np.round(v, 6).tolist() for k, v in per_seed.items()},
           "intervals": {k: stats.t_interval(v) for k, v in per_seed.items()},
           "tests": {"held_out_vs_stage_II_only_null": stats.paired_test(per_seed["held_out"],
                                                                         per_seed["stage_II_only_null"]),
                     "held_out_vs_vision_only": stats.paired_test(per_seed["held_out"],
                                                                  per_seed["held_out_vision_only"]),
                     "held_out_vs_language_only": stats.paired_test(per_seed["held_out"],
                                                                    per_seed["held_out_language_only"]),
                     "held_out_vs_in_sample": stats.paired_test(per_seed["held_out"],
                                                                per_seed["in_sample_reference"])},
           "folds": folds, "fold_trials": fold_trials}
    out["verdict"] = verdict(out["tests"])
    return out


def verdict(tests):
    """The evidence rule: generalisation is shown when the held-out figure beats the null
    (no abstract word learned) in the paired test; language steers when it also beats the
    vision-only ablation."""
    shown = stats.beats(tests["held_out_vs_stage_II_only_null"], +1)
    steers = stats.beats(tests["held_out_vs_vision_only"], +1)
    return {"generalises_beyond_null": bool(shown), "language_needed": bool(steers)}


def whole_run_figures(base):
    """Accuracy and ablations of the full run (every command trained), per seed."""
    seqs = stage_sequences(base.dataset, (2, 3))
    abstract = stage_sequences(base.dataset, (3,))
    per = {"accuracy_after_III": trials(base, 3, seqs).mean(1),
           "accuracy_after_III_abstract": trials(base, 3, abstract).mean(1),
           "vision_only_after_III": trials(base, 3, seqs, ("words",)).mean(1),
           "language_only_after_III": trials(base, 3, seqs, ("features",)).mean(1),
           "both_silent_after_III": trials(base, 3, seqs, ("words", "features")).mean(1),
           "accuracy_after_II": trials(base, 2, stage_sequences(base.dataset, (2,))).mean(1)}
    return {"intervals": {k: stats.t_interval(v) for k, v in per.items()},
            "per_seed": {k: np.round(v, 6).tolist() for k, v in per.items()},
            "tests": {"full_vs_vision_only": stats.paired_test(per["accuracy_after_III"],
                                                               per["vision_only_after_III"]),
                      "full_vs_language_only": stats.paired_test(per["accuracy_after_III"],
                                                                 per["language_only_after_III"])}}


def reused_full_run(path, dataset, config):
    """The stage results of a full run saved before (same lexicon), to start folds from."""
    blob = checkpoint.read(path, dataset["lexicon"])
    dtype = getattr(torch, config.dtype)
    results = [SimpleNamespace(w_in=st["w_in"].to(dtype), w_out=st["w_out"].to(dtype)) for st in blob["stages"]]
    meta = json.loads((Path(path).parent / "metrics.json").read_text())
    return {"_results": results, "train_seconds": meta["train_seconds"]}


def run_all(data_path, out, quick=False, splits=("loo", "tool_pairs", "basic_pairs"), max_epochs=None, log=print,
            full_max_epochs=None, reuse=False, fold_range=None):
    """full_max_epochs: the full run's epoch cap per stage (default: the preset's); reuse: start
    from OUT/runs/full saved by an earlier call with the same config instead of training it."""
    pin_fused_libraries()
    dataset = load_dataset(data_path)
    config = get_preset("default", data_path=str(data_path), **(QUICK if quick else {}))
    if full_max_epochs:
        config = replace(config, max_epochs=full_max_epochs)
    if reuse:      # the folds continue the saved run: its config (the preset may have changed since)
        path = Path(out) / "runs" / "full" / "checkpoint.pt"
        config = Config.from_dict(checkpoint.read(path, dataset["lexicon"])["config"])
    max_epochs = max_epochs or config.max_epochs
    lower, upper = normalisation_limits(dataset, config)
    out = Path(out)
    t0 = time.perf_counter()
    if reuse:
        m = reused_full_run(out / "runs" / "full" / "checkpoint.pt", dataset, config)
        log(f"full run reused from {out / 'runs' / 'full'}")
    else:
        m = train_run(config, out / "runs" / "full", dataset=dataset, show_progress=False)
        log(f"full run: {config.seeds} seeds in {m['train_seconds']:.0f} s")
    base = Run(out / "runs" / "full", dataset=dataset)
    result = {"data": str(data_path), "lexicon_sha256": dataset["lexicon_sha256"], "config": config.to_dict(),
              "fold_max_epochs": max_epochs, "full_run": whole_run_figures(base),
              "full_train_seconds": m["train_seconds"], "splits": {}}
    for split in splits:
        reason, folds = split_folds(dataset, split)
        if fold_range is not None:
            folds = folds[fold_range]
        if reason:
            result["splits"][split] = {"applicable": False, "reason": reason}
            log(f"{split}: not applicable ({reason})")
            continue
        t = time.perf_counter()
        fold_weights, converged, seed_epochs = train_folds(dataset, config, m["_results"], folds, lower, upper,
                                                           max_epochs)
        r = evaluate_split(base, folds, fold_weights)
        r.update(applicable=True, folds_n=len(folds), networks=len(folds) * config.seeds,
                 converged_stage_III=converged, seed_epochs=seed_epochs, seconds=time.perf_counter() - t)
        result["splits"][split] = r
        log(f"{split}: {len(folds)} folds x {config.seeds} seeds in {r['seconds']:.0f} s; held out "
            f"{r['intervals']['held_out']['mean']:.3f}, null {r['intervals']['stage_II_only_null']['mean']:.3f}, "
            f"vision only {r['intervals']['held_out_vision_only']['mean']:.3f}")
    result["seconds"] = time.perf_counter() - t0
    return result


def main(argv=None):
    p = argparse.ArgumentParser(description="Held-out commands: leave-one-out, two tools' abstract commands, "
                                "basic pairs; closed loop, paired tests over seeds -> OUT/generalisation.json")
    p.add_argument("--data", default="data/dataset_v1.json")
    p.add_argument("--out", required=True, help="output folder (run folders go to OUT/runs)")
    p.add_argument("--quick", action="store_true", help="CI size: 3 seeds, 300 epochs")
    p.add_argument("--max-epochs", type=int, help="epoch cap of the held-out folds' stages (default: the preset's)")
    p.add_argument("--splits", default="loo,tool_pairs,basic_pairs")
    p.add_argument("--full-max-epochs", type=int, help="epoch cap of the full run's stages (default: the preset's)")
    p.add_argument("--folds", help="START:STOP, only these folds of each split (with --reuse: parts of a split "
                   "in several processes; lexicon_report combines them)")
    p.add_argument("--reuse", action="store_true", help="start the folds from OUT/runs/full (same config) "
                   "instead of training it: splits can run in separate processes")
    a = p.parse_args(argv)
    torch.set_flush_denormal(True)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", flush=True)
    splits = tuple(a.splits.split(","))
    unknown = [s for s in splits if s not in SPLITS]
    if unknown:
        p.error(f"--splits: unknown split(s) {', '.join(unknown)} (known: {', '.join(SPLITS)})")
    if a.folds and not re.fullmatch(r"\d+:\d+", a.folds):
        p.error(f"--folds takes START:STOP, two whole numbers, not {a.folds!r}")
    fold_range = slice(*map(int, a.folds.split(":"))) if a.folds else None
    try:
        r = run_all(a.data, a.out, a.quick, splits, a.max_epochs, log, a.full_max_epochs, a.reuse, fold_range)
    except (DatasetError, checkpoint.CheckpointError) as e:
        p.exit(2, f"{p.prog}: {e}\n")
    Path(a.out).mkdir(parents=True, exist_ok=True)
    name = "generalisation.json" if not a.reuse else f"generalisation_{'_'.join(splits)}.json"
    if a.folds:
        name = name.replace(".json", f"_folds{a.folds.replace(':', '-')}.json")
    (Path(a.out) / name).write_text(json.dumps(r, indent=1))
    log(f"wrote {Path(a.out) / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
