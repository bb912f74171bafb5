"""python -m grounding_lab.evidence --out results [--quick]: every training, null model,
ablation and paired test behind results/report.md.

For each preset: the trained networks (25 seeds), the three null models (nulls.py), each
measured per seed by measures.per_seed, the claims table (claims.py). The default preset is
trained with both stage I versions (the file's paired sequences and Sect. 5.1's split) and
its stage I is the one docs/network.md argues from these figures. The paper preset is also
trained over a learning-rate x momentum grid. Writes OUT/evidence.json; the run folders
(checkpoints) go to OUT/runs/ (not committed).
"""
import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from . import claims, measures, nulls, stats
from .config import get_preset
from .data import load_dataset
from .evaluate import Run
from .train import SHIPPED_SEED_CRITERION, train_run

SHUFFLE_SEED = 20170101          # the derangements of the shuffled-label null
GRID_LEARNING_RATES = (0.01, 0.05, 0.2)
GRID_MOMENTA = (0.0, 0.5, 0.9)
QUICK = {"seeds": 3, "max_epochs": 300}


class Log:
    def __init__(self):
        self.t0 = time.perf_counter()

    def __call__(self, msg):
        print(f"[{time.perf_counter() - self.t0:6.0f} s] {msg}", flush=True)


def null_runs(run_dir, dataset):
    """The trained run and its untrained / stage-I-only stand-ins, as evaluate.Run objects."""
    trained = Run(run_dir, dataset=dataset)
    blob = trained.blob
    from .stages import initial_weights
    init = initial_weights(trained.config)
    st1 = blob["stages"][0]
    untrained = Run(None, blob=dict(blob, stages=nulls.stand_in_stages(init)), dataset=dataset)
    stage1 = Run(None, blob=dict(blob, stages=nulls.stand_in_stages((st1["w_in"], st1["w_out"]))), dataset=dataset)
    return trained, untrained, stage1


def as_lists(per_seed):
    return {k: np.round(v, 6).tolist() for k, v in per_seed.items()}


def train_with_nulls(name, config, dataset, runs, log):
    """Train `config`, its shuffled-label null (from the same stage I), measure all four."""
    t0 = time.perf_counter()
    m = train_run(config, runs / name, dataset=dataset, show_progress=False)
    log(f"{name}: trained {config.seeds} seeds in {m['train_seconds']:.0f} s, best seed {m['best_seed']}")
    shuffled = nulls.shuffle_labels(dataset, SHUFFLE_SEED)
    ms = train_run(config, runs / f"{name}_shuffled", dataset=shuffled, prior=m["_results"][:1], show_progress=False)
    log(f"{name}: shuffled-label null trained (II, III) in {ms['train_seconds']:.0f} s")
    trained, untrained, stage1 = null_runs(runs / name, dataset)
    shuffled_run = Run(runs / f"{name}_shuffled", dataset=dataset)   # evaluated on the true commands
    measured = {"trained": measures.per_seed(trained), "untrained": measures.per_seed(untrained),
                "stage_I_only": measures.per_seed(stage1), "shuffled_labels": measures.per_seed(shuffled_run)}
    log(f"{name}: measured trained and 3 nulls")
    return {"config": config.to_dict(), "best_seed": m["best_seed"], "train_seconds": m["train_seconds"],
            "shuffled_train_seconds": ms["train_seconds"], "stages": m["stages"],
            "shuffled_stages": ms["stages"], "wall_seconds": time.perf_counter() - t0,
            "claims": claims.claims_table(measured),
            "II_vs_III": {
                "accuracy_after_III": stats.paired_test(measured["trained"]["accuracy_after_III"],
                                                        measured["trained"]["accuracy_after_II"]),
                "accuracy_after_III_basic": stats.paired_test(measured["trained"]["accuracy_after_III_basic"],
                                                              measured["trained"]["accuracy_after_II"]),
                "dtw": stats.paired_test(measured["trained"]["own_target_dtw_after_III"],
                                         measured["trained"]["own_target_dtw_after_II"])},
            "confusions": {"after_II": measures.confusions(trained, 2), "after_III": measures.confusions(trained, 3)},
            "per_seed": {k: as_lists(v) for k, v in measured.items()},
            "intervals": {k: {f: stats.t_interval(x) for f, x in v.items()} for k, v in measured.items()}}


GRID_FIGURES = ("accuracy_after_II", "accuracy_after_III", "accuracy_after_III_abstract",
                "fig4_diagonal_iterative", "fig4_diagonal_non_iterative", "fig4_PAINT_nearest_CUT",
                "fig4_paper_pattern", "fig7_paper_pattern", "III_minus_II_accuracy")


def grid_point(config, dataset, runs, name):
    m = train_run(config, runs / name, dataset=dataset, show_progress=False)
    per = measures.per_seed(Run(runs / name, dataset=dataset))
    return {"learning_rate": config.learning_rate, "momentum": config.momentum,
            "train_seconds": m["train_seconds"],
            "seeds_converged": {s: v["seeds_converged"] for s, v in m["stages"].items()},
            "figures": {f: stats.t_interval(per[f]) for f in GRID_FIGURES if f in per},
            "seeds_with_paper_pattern": {f: int(per[f].sum()) for f in ("fig4_paper_pattern", "fig7_paper_pattern")},
            "paired_II_vs_III": stats.paired_test(per["accuracy_after_III"], per["accuracy_after_II"])}


def sensitivity(base, dataset, runs, log, quick, reuse=None):
    points = []
    lrs, moms = ((0.05, 0.2), (0.9,)) if quick else (GRID_LEARNING_RATES, GRID_MOMENTA)
    for lr in lrs:
        for mom in moms:
            cfg = replace(base, learning_rate=lr, momentum=mom)
            points.append(grid_point(cfg, dataset, runs, f"paper_lr{lr}_m{mom}"))
            log(f"grid lr {lr} momentum {mom}: after II {points[-1]['figures']['accuracy_after_II']['mean']:.3f}, "
                f"after III {points[-1]['figures']['accuracy_after_III']['mean']:.3f}")
    return points


def main(argv=None):
    p = argparse.ArgumentParser(description="Train every condition (presets, both stage I versions, null models, "
                                "the paper preset's sensitivity grid), measure per seed, test paired over seeds "
                                "-> OUT/evidence.json.")
    p.add_argument("--out", default="results", help="results folder (evidence.json; run folders under OUT/runs)")
    p.add_argument("--quick", action="store_true", help="CI size: 3 seeds, 300 epochs, a 2-point grid")
    p.add_argument("--data", help="dataset file (default data/dataset_v1.json)")
    a = p.parse_args(argv)
    out = Path(a.out)
    runs = out / "runs"
    log = Log()
    size = QUICK if a.quick else {}
    data_path = a.data or "data/dataset_v1.json"
    dataset = load_dataset(data_path)
    ev = {"quick": a.quick, "data": data_path, "shipped_seed_criterion": SHIPPED_SEED_CRITERION,
          "shuffle_seed": SHUFFLE_SEED, "verdict_rule": claims.__doc__.split("\n\n")[1].replace("\n", " "),
          "chance_accuracy": measures.CHANCE, "presets": {}}
    default = get_preset("default", data_path=data_path, **size)
    paper = get_preset("paper", data_path=data_path, **size)
    for name, cfg in (("default", default),
                      ("default_other_stage_one", replace(default, stage_one="split" if default.stage_one == "paired"
                                                          else "paired")),
                      ("paper", paper)):
        ev["presets"][name] = train_with_nulls(name, cfg, dataset, runs, log)
    ev["sensitivity"] = {"base": paper.to_dict(), "seeds": paper.seeds,
                         "points": sensitivity(paper, dataset, runs, log, a.quick)}
    ev["seconds"] = time.perf_counter() - log.t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "evidence.json").write_text(json.dumps(ev, indent=1))
    log(f"wrote {out / 'evidence.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
