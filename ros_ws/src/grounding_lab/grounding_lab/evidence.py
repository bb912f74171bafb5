"""python -m grounding_lab.evidence --out results [--quick]: every training, null model,
ablation and paired test behind results/report.md.

For each preset: the trained networks (25 seeds), the three null models (nulls.py), each
measured per seed by measures.per_seed, the claims table (claims.py). The default preset is
trained with both stage I versions (the file's paired sequences and Sect. 5.1's split) and
its stage I is the one docs/network.md argues from these figures. The paper preset is also
trained over a learning-rate x momentum grid. Writes OUT/evidence.json; the run folders
(checkpoints) go to OUT/runs/ (not committed).

Every preset's claims are also judged under two perturbations (`--perturb`), each trained
and measured like the preset itself: the native build (GROUNDING_LAB_BUILD=native, its
sums in another order) and the data set's joints jittered at JITTER_RAD (seeded; the scale
by which a recording on another CPU differed before recording was made portable). A claim
whose verdict changes under either is marked fragile, with every verdict beside it.
"""
import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from . import claims, evaluate, fused, measures, nulls, provenance, stats, sweep
from .config import get_preset
from .data import Layout, load_dataset
from .evaluate import Run
from .stages import train_stages
from .train import SHIPPED_SEED_CRITERION, train_run

SHUFFLE_SEED = 20170101          # the derangements of the shuffled-label null: seed + group
SHUFFLE_GROUPS = 5               # seed k hears the words of derangement k % 5
GRID_LEARNING_RATES = (0.01, 0.05, 0.2)
GRID_MOMENTA = (0.5, 0.9)
GRID_SEEDS = 5                   # per grid point (the preset point itself: 25, in the presets part)
QUICK = {"seeds": 3, "max_epochs": 300}
PERTURBATIONS = ("native", "jitter")
JITTER_RAD = 1e-4                # N(0, JITTER_RAD) on every joint angle of every recording
JITTER_SEED = 20170102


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


def jitter_joints(dataset, scale=JITTER_RAD, seed=JITTER_SEED):
    """A copy of dataset whose recorded joint angles carry seeded N(0, scale) noise (one draw
    per action, so the three stages keep sharing one recording), joints_norm recomputed."""
    import copy

    from icub_sim.normalisation import NormalisationRange
    rng = np.random.default_rng(seed)
    norm = NormalisationRange.from_dict(dataset["normalisation"])
    out = copy.deepcopy(dataset)
    noise = {}
    for seq in out["sequences"]:
        joints = np.asarray(seq["joints_rad"], float)
        if seq["action"] not in noise:
            noise[seq["action"]] = rng.normal(0.0, scale, joints.shape)
        joints = joints + noise[seq["action"]]
        seq["joints_rad"] = np.round(joints, 6).tolist()
        seq["joints_norm"] = np.round(norm.normalise(joints), 6).tolist()
    out["jitter"] = {"scale_rad": scale, "seed": seed}
    return out


def perturbed_claims(part, data_path, dataset, runs, log, size, kind):
    """The preset part's claims table under one perturbation (PERTURBATIONS)."""
    config = preset_config(part, data_path, size)
    if kind == "native":
        if not fused.available(name="native"):
            return {"kind": kind, "error": "the native build does not compile here"}
        os.environ[fused.BUILD_VARIABLE] = "native"
    else:
        dataset = jitter_joints(dataset)
    result = train_with_nulls(f"{part}.{kind}", config, dataset, runs, log, figures=False)
    return {"kind": kind, "provenance": provenance.of(config), "jitter_rad": JITTER_RAD if kind == "jitter" else None,
            "claims": [{k: row[k] for k in ("key", "verdict", "worst_p", "trained")} for row in result["claims"]],
            "best_seed": result["best_seed"]}


def mark_fragile(preset, perturbed):
    """Each claim row gets every perturbation's verdict, and `fragile` when one differs."""
    for row in preset["claims"]:
        row["perturbed"] = {}
        for kind, got in perturbed.items():
            other = next((r for r in got.get("claims", []) if r["key"] == row["key"]), None)
            if other is not None:
                row["perturbed"][kind] = other
        row["fragile"] = any(o["verdict"] != row["verdict"] for o in row["perturbed"].values())
    return preset


def as_lists(per_seed):
    return {k: np.round(v, 6).tolist() for k, v in per_seed.items()}


def train_with_nulls(name, config, dataset, runs, log, shuffled=True, figures=True):
    """Train `config`, its shuffled-label null (from the same stage I), measure all four.
    figures: also write the run's figures and report (grounding_evaluate)."""
    t0 = time.perf_counter()
    m = train_run(config, runs / name, dataset=dataset, show_progress=False)
    log(f"{name}: trained {config.seeds} seeds in {m['train_seconds']:.0f} s, shipped seed {m['best_seed']}")
    if figures:
        evaluate.evaluate(runs / name)      # the run's figures and report (grounding_evaluate), before the nulls
        log(f"{name}: evaluated (figures, report)")
    trained, untrained, stage1 = null_runs(runs / name, dataset)
    measured = {"trained": measures.per_seed(trained), "untrained": measures.per_seed(untrained),
                "stage_I_only": measures.per_seed(stage1)}
    ms = None
    if shuffled:
        groups = [nulls.shuffle_labels(dataset, SHUFFLE_SEED + g) for g in range(SHUFFLE_GROUPS)]
        ms = train_run(config, runs / f"{name}_shuffled", dataset=dataset, prior=m["_results"][:1],
                       show_progress=False, group_datasets=groups,
                       group_of=np.arange(config.seeds) % SHUFFLE_GROUPS)
        log(f"{name}: shuffled-label null trained (II, III) in {ms['train_seconds']:.0f} s")
        # evaluated on the true commands, like every other condition
        measured["shuffled_labels"] = measures.per_seed(Run(runs / f"{name}_shuffled", dataset=dataset))
    log(f"{name}: measured trained and {len(measured) - 1} nulls")
    return {"config": config.to_dict(), "best_seed": m["best_seed"], "train_seconds": m["train_seconds"],
            "shuffled_train_seconds": ms["train_seconds"] if ms else None, "stages": m["stages"],
            "shuffled_stages": ms["stages"] if ms else None, "wall_seconds": time.perf_counter() - t0,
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


def grid_runs(configs, dataset, log):
    """Train every config (same seeds, differing only in learning rate / momentum / classic
    Jordan) in one batched call per classic setting, then measure each like any run."""
    from .data import normalisation_limits
    from .stages import initial_weights
    from .train import stage_blob
    base = configs[0]
    lower, upper = normalisation_limits(dataset, base)
    init = initial_weights(base, Layout.of(dataset))
    S, points = base.seeds, []
    for classic in sorted({c.classic_jordan for c in configs}):
        batch = [c for c in configs if c.classic_jordan == classic]
        cfg = replace(base, classic_jordan=classic)
        start = tuple(torch.cat([w] * len(batch)) for w in init)
        lr = np.repeat([c.learning_rate for c in batch], S)
        mom = np.repeat([c.momentum for c in batch], S)
        t0 = time.perf_counter()
        results = train_stages(dataset, cfg, lower, upper, start=start, learning_rate=lr, momentum=mom)
        seconds = time.perf_counter() - t0
        log(f"grid: {len(batch)} settings x {S} seeds (classic Jordan {classic}) trained in {seconds:.0f} s")
        for i, c in enumerate(batch):
            part = slice(i * S, (i + 1) * S)
            stages = [dict(stage_blob(r), w_in=r.w_in[part].double(), w_out=r.w_out[part].double()) for r in results]
            blob = {"config": c.to_dict(), "normalisation": {"lower": list(map(float, lower)),
                                                            "upper": list(map(float, upper))},
                    "seeds": list(range(c.first_seed, c.first_seed + S)), "best_seed": c.first_seed, "stages": stages}
            per = measures.per_seed(Run(None, blob=blob, dataset=dataset))
            points.append({"learning_rate": c.learning_rate, "momentum": c.momentum, "classic_jordan": classic,
                           "train_seconds_batch": seconds,
                           "seeds_converged": {str(k + 1): int(r.converged[part].sum()) for k, r in enumerate(results)},
                           "figures": {f: stats.t_interval(per[f]) for f in GRID_FIGURES if f in per},
                           "seeds_with_paper_pattern": {f: int(per[f].sum()) for f in ("fig4_paper_pattern",
                                                                                        "fig7_paper_pattern")},
                           "paired_II_vs_III": stats.paired_test(per["accuracy_after_III"], per["accuracy_after_II"])})
            log(f"grid lr {c.learning_rate} momentum {c.momentum} classic {classic}: after II "
                f"{points[-1]['figures']['accuracy_after_II']['mean']:.3f}, after III "
                f"{points[-1]['figures']['accuracy_after_III']['mean']:.3f}")
    return points


def default_run_name(stage_one=None):
    """The run folder of the default preset with this stage I (the preset's own by default)."""
    return f"default_{stage_one or get_preset('default').stage_one}"


PRESET_RUNS = ("default_paired", "default_split", "paper")


def preset_config(name, data_path, size):
    """The config of one of PRESET_RUNS: the paper preset, or the default with a stage I."""
    if name == "paper":
        return get_preset("paper", data_path=data_path, **size)
    return get_preset("default", data_path=data_path, stage_one=name.split("_")[1], **size)


def grid_part(data_path, dataset, log, quick):
    """The paper preset over learning rate x momentum, and classic Jordan training at the
    paper preset's own rate and momentum, all networks of one kind in one batched call."""
    paper = get_preset("paper", data_path=data_path, **(QUICK if quick else {"seeds": GRID_SEEDS}))
    lrs, moms = ((0.05, 0.2), (0.9,)) if quick else (GRID_LEARNING_RATES, GRID_MOMENTA)
    configs = [replace(paper, learning_rate=lr, momentum=m) for lr in lrs for m in moms]
    configs.append(replace(paper, classic_jordan=True))
    points = grid_runs(configs, dataset, log)
    return {"base": paper.to_dict(), "seeds": paper.seeds, "points": [p for p in points if not p["classic_jordan"]],
            "classic_jordan": next(p for p in points if p["classic_jordan"])}


def write_json(path, obj, indent=None):
    """Whole or not at all: a temporary file renamed into place."""
    tmp = Path(path).with_name(Path(path).name + ".tmp")
    tmp.write_text(json.dumps(obj, indent=indent))
    tmp.replace(path)


def main(argv=None):
    p = argparse.ArgumentParser(description="Train every condition (presets, both stage I versions, null models, "
                                "the paper preset's sensitivity grid), measure per seed, test paired over seeds "
                                "-> OUT/evidence.json.")
    p.add_argument("--out", default="results", help="results folder (evidence.json; run folders under OUT/runs)")
    p.add_argument("--quick", action="store_true", help="CI size: 3 seeds, 300 epochs, a 2-point grid")
    p.add_argument("--data", help="dataset file (default data/dataset_v1.json)")
    p.add_argument("--perturb", choices=PERTURBATIONS, help="with --part PRESET: judge its claims under this "
                   "perturbation (evidence_PRESET.KIND.json, merged as the claims' fragility)")
    parts = PRESET_RUNS + ("grid",)
    p.add_argument("--part", choices=("all",) + parts + ("merge", "default-run"), default="all",
                   help="one of the independent parts (" + ", ".join(parts) + ": separate processes can share "
                        "the cores), merge: join the parts into evidence.json, default-run: print the default "
                        "preset's run folder; all: every part and perturbation as Ray tasks (grounding_lab.sweep), "
                        "then merge")
    p.add_argument("--only", help="with --part all: only these tasks (comma-separated: " + ", ".join(
        parts + tuple(f"{x}.{k}" for x in PRESET_RUNS for k in PERTURBATIONS)) + "), then no merge")
    sweep.add_ray_options(p)
    a = p.parse_args(argv)
    out = Path(a.out)
    runs = out / "runs"
    out.mkdir(parents=True, exist_ok=True)
    log = Log()
    size = QUICK if a.quick else {}
    data_path = a.data or "data/dataset_v1.json"
    if a.part == "default-run":
        print(runs / default_run_name())
        return 0
    if a.part == "all":
        # every part in a worker process of its own, like the separate processes they once were
        try:
            tasks = sweep.evidence_tasks(a.quick, data_path, a.only)
        except ValueError as e:
            p.error(str(e))
        if not Path(data_path).is_file():
            p.exit(2, f"{p.prog}: data set {data_path} does not exist\n")
        try:
            sweep.run(tasks, out, a.address, a.workers, log)
        except sweep.SweepStopped:
            return 130
        if a.only:
            return 0
    todo = (a.part,) if a.part in parts else ()
    if todo:
        dataset = load_dataset(data_path)
    if a.perturb:
        if a.part not in PRESET_RUNS:
            p.error(f"--perturb needs --part one of {', '.join(PRESET_RUNS)}")
        t0 = time.perf_counter()
        result = perturbed_claims(a.part, data_path, dataset, runs, log, size, a.perturb)
        write_json(out / f"evidence_{a.part}.{a.perturb}.json", {"result": result, "seconds": time.perf_counter() - t0})
        log(f"{a.part} under {a.perturb} done")
        return 0
    for part in todo:
        t0 = time.perf_counter()
        if part == "grid":
            result = grid_part(data_path, dataset, log, a.quick)
        else:
            result = train_with_nulls(part, preset_config(part, data_path, size), dataset, runs, log)
        result["provenance"] = provenance.of(preset_config(part, data_path, size) if part != "grid"
                                             else get_preset("paper", data_path=data_path))
        write_json(out / f"evidence_{part}.json", {"result": result, "seconds": time.perf_counter() - t0})
        log(f"{part} done")
    if a.part in ("all", "merge"):
        got = {part: json.loads((out / f"evidence_{part}.json").read_text()) for part in parts}
        perturbed_files = {(part, kind): out / f"evidence_{part}.{kind}.json" for part in PRESET_RUNS
                           for kind in PERTURBATIONS}
        perturbed = {part: {kind: json.loads(f.read_text())["result"] for (pp, kind), f in perturbed_files.items()
                            if pp == part and f.is_file()} for part in PRESET_RUNS}
        presets = {part: mark_fragile(got[part]["result"], perturbed[part]) for part in PRESET_RUNS}
        ev = {"quick": a.quick, "data": data_path,
              "provenance": provenance.of(get_preset("default", data_path=data_path)),
              "perturbations": {"kinds": [k for k in PERTURBATIONS if any(k in v for v in perturbed.values())],
                                "jitter_rad": JITTER_RAD, "jitter_seed": JITTER_SEED},
              "shipped_seed_criterion": SHIPPED_SEED_CRITERION,
              "shuffle_seed": SHUFFLE_SEED, "verdict_rule": " ".join(claims.__doc__.split("\n\n")[1].split()),
              "chance_accuracy": measures.chance(load_dataset(data_path)["lexicon"]),
              "default_stage_one": get_preset("default").stage_one,
              "presets": presets,
              "sensitivity": got["grid"]["result"],
              "seconds": {part: got[part]["seconds"] for part in parts}}
        write_json(out / "evidence.json", ev, indent=1)
        for part in parts:
            (out / f"evidence_{part}.json").unlink()
        for f in perturbed_files.values():
            f.unlink(missing_ok=True)
        log(f"wrote {out / 'evidence.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
