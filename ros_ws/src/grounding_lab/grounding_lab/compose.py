"""Held-out evaluation of every model family by the same code.

    python -m grounding_lab.compose --data data/dataset_many_to_many.json --models jordan,transfer,mtrnn \
        --out results/generalisation/models/many_to_many [--seeds 25] [--splits loo,tool_pairs] [--quick]

For each model: one full run (stages I-III, every command; its checkpoint carries the model name
and configuration), then per split every fold x seed trains stage III from the full run's stage II
without the fold's commands (one batch), and a shuffled-label null trains the same folds with the
abstract commands' words deranged. On the held-out trials (the same trials for every condition):

- held out: the fold's networks after stage III;
- nulls: the same networks after stage II (before any abstract word), untrained (the initial
  parameters), shuffled labels; ablations: vision only (words silent), language only (features
  silent);
- per trial: command accuracy (the closed-loop movement's DTW is smallest to its own action's
  recorded trajectory among all actions and among its class: measures.accuracy's rule), class
  accuracy (the nearest action is of the command's class, iterative or not) and pair accuracy
  (among the seen tool's actions, its own is nearest).

Per seed the share over every held-out trial of the split; mean with a 95% t-interval; a claim is
shown only when the held-out figure beats every null in a Wilcoxon test paired over seeds
(stats.paired_test, p < 0.05, positive mean difference). Model against model: the same test,
seed k against seed k. Nothing here knows a model's insides: it calls models.run.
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

from . import checkpoint, dtw, models, nulls, scoring, stats, sweep
from .config import get_preset
from .data import Layout, denormalise, load_dataset, normalisation_limits, stage_sequences
from .generalisation import fold_name, key, split_folds
from .patterns import build_patterns
from .stage_one import stage_patterns
from .trainer import seed_list

SILENCE = {"words": ("in_action", "in_object"), "features": ("in_features",)}
MEASURES = ("command", "class", "pair")
NULLS = ("stage_II_only", "untrained", "shuffled_labels")
SHUFFLES = 5


class Scorer:
    """Closed-loop movements of any model scored against the recorded targets."""

    def __init__(self, dataset, config, lower, upper):
        self.dataset, self.lower, self.upper = dataset, lower, upper
        self.config = replace(config, dtype="float64")
        self.names, self.targets = scoring.reference_targets(dataset)
        acts = dataset["lexicon"]["actions"]
        self.iterative_of = {a["name"]: a["iterative"] for a in acts}
        self.affords = {}           # a tool's actions, from the commands heard with it (grown lexicons share actions)
        for seq in dataset["sequences"]:
            if seq["stage"] == 2:
                self.affords.setdefault(seq["tool"], set()).add(seq["action"])

    def patterns(self, seqs, silence=()):
        pats = build_patterns(self.dataset, seqs, self.config, self.lower, self.upper)
        for group in silence:
            for cols in SILENCE[group]:
                pats.static[:, getattr(pats.layout, cols)] = 0.0
        return pats

    def trials(self, name, params, seqs, model_config, silence=()):
        """{measure: (S, n) bool} for these sequences."""
        pats = self.patterns(seqs, silence)
        y, _ = models.run(name, models.to(params, torch.float64), pats, True, model_config)
        lay = pats.layout
        motor = y[..., lay.out_joints].permute(1, 2, 0, 3).numpy()            # (S, N, T, J)
        start = np.broadcast_to(pats.joints[:, 0].numpy()[None, :, None],
                                (motor.shape[0], motor.shape[1], 1, lay.n_joint))
        produced = denormalise(np.concatenate([start, motor], 2), self.lower, self.upper)
        d = dtw.matrix(produced, self.targets)                                 # (S, N, A)
        s = scoring.nearest_scores(d, pats, self.names, self.iterative_of)
        truth = np.array([self.names.index(a) for a in pats.actions])
        it = np.array([self.iterative_of[a] for a in self.names])
        cls = it[s["nearest"]] == it[truth][None]
        tool_cols = np.array([[b in self.affords.get(t, ()) for b in self.names] for t in pats.tools])
        pair = np.where(tool_cols[None], d, np.inf).argmin(-1) == truth[None]
        return {"command": s["correct_all"] & s["correct_class"], "class": cls, "pair": pair}


def shuffled(dataset, held, seed):
    """The dataset with the trained abstract commands' words deranged (the held-out ones untouched)."""
    import copy
    out = copy.deepcopy(dataset)
    idx = [i for i, s in enumerate(out["sequences"]) if s["stage"] == 3 and key(s) not in held]
    words = [(out["sequences"][i]["action_word"], out["sequences"][i]["object_word"]) for i in idx]
    perm = nulls.derangement(len(idx), np.random.default_rng(seed))
    for i, j in zip(idx, perm):
        out["sequences"][i]["action_word"], out["sequences"][i]["object_word"] = words[j]
    return out


def full_run(name, dataset, config, mc, lower, upper, max_epochs, out_dir=None, extra=None):
    """Stages I-III of every seed; [init params, after I, after II, after III] and the records."""
    fam = models.get(name)
    layout = Layout.of(dataset)
    init = fam.init(config, mc, layout, seed_list(config), getattr(torch, config.dtype), dataset=dataset,
                    lower=lower, upper=upper)
    t0 = time.perf_counter()
    stages = fam.train_stages(dataset, config, mc, lower, upper, max_epochs)
    seconds = time.perf_counter() - t0
    if out_dir is not None:
        save_run(out_dir, name, mc, config, dataset, lower, upper, stages, extra)
    return [init] + [r.params for r in stages], stages, seconds


def save_run(out_dir, name, mc, config, dataset, lower, upper, stages, extra=None):
    """checkpoint.pt (every seed after every stage) and best.pt (the seed of lowest stage III training
    MSE, train.SHIPPED_SEED_CRITERION), each with its export for the live node."""
    seeds = seed_list(config)
    blobs = [{"params": {k: v.double() for k, v in r.params.items()}, "epochs": np.asarray(r.epochs).tolist(),
              "converged": np.asarray(r.converged).tolist(),
              "mse_end": None if r.mse_end is None else np.asarray(r.mse_end).tolist()} for r in stages]
    if models.trait(name, "PAPER_FORMAT"):
        for b in blobs:
            b.update(w_in=b["params"]["w_in"], w_out=b["params"]["w_out"])
    best = seeds[int(np.argmin(stages[-1].mse_end))] if stages[-1].mse_end is not None else seeds[0]
    out_dir = Path(out_dir)
    checkpoint.save(out_dir / "checkpoint.pt", config, dataset, lower, upper, blobs, seeds, best, extra, model=name,
                    model_config=mc)
    k = seeds.index(best)
    one = [dict(b, params=models.select(b["params"], slice(k, k + 1)),
                **({"w_in": b["w_in"][k:k + 1], "w_out": b["w_out"][k:k + 1]} if "w_in" in b else {})) for b in blobs]
    checkpoint.save(out_dir / "best.pt", config, dataset, lower, upper, one, [best], best, extra, model=name,
                    model_config=mc)
    return best


def train_split(name, dataset, config, mc, start, folds, lower, upper, max_epochs, shuffle=False):
    """Stage III for every fold x seed (x derangement for the null) in one batch, from `start`
    (the full run's stage II). -> [params (S, ...) per fold], StageParams."""
    fam = models.get(name)
    S = config.seeds
    groups, group_of, fold_of = [], [], []
    for f, fold in enumerate(folds):
        held = set(fold)
        variants = [shuffled(dataset, held, 1000 * f + v) for v in range(SHUFFLES)] if shuffle else [dataset]
        base = len(groups)
        for ds in variants:
            seqs = [s for s in stage_sequences(ds, config.stage_sets[2]) if key(s) not in held]
            groups.append(build_patterns(ds, seqs, config, lower, upper))
        for k in range(S):
            group_of.append(base + (k % SHUFFLES if shuffle else 0))
            fold_of.append(f)
    cfg3 = stage_patterns(dataset, config, 3, lower, upper)[1]
    params = models.repeat(start, len(folds))
    r = fam.train_stage3(params, groups, np.array(group_of), cfg3, mc, max_epochs)
    return [models.select(r.params, slice(f * S, (f + 1) * S)) for f in range(len(folds))], r


def per_seed(fold_trials):
    """{measure: (S,)} from [per fold {measure: (S, n)}]."""
    return {m: np.concatenate([np.asarray(t[m], float) for t in fold_trials], 1).mean(1) for m in MEASURES}


def evaluate_split(name, scorer, mc, params_by_stage, folds, fold_params, null_params):
    cond = {c: [] for c in ("held_out", "vision_only", "language_only", "trained_commands", "in_sample")
            + tuple(NULLS)}
    per_fold = []
    all_seqs = stage_sequences(scorer.dataset, (2, 3))
    for fold, fp, npar in zip(folds, fold_params, null_params):
        held = [s for s in all_seqs if key(s) in set(fold)]
        kept = [s for s in all_seqs if key(s) not in set(fold)]
        got = scorer.trials(name, fp, held, mc)
        cond["held_out"].append(got)
        cond["vision_only"].append(scorer.trials(name, fp, held, mc, ("words",)))
        cond["language_only"].append(scorer.trials(name, fp, held, mc, ("features",)))
        cond["trained_commands"].append(scorer.trials(name, fp, kept, mc))
        cond["in_sample"].append(scorer.trials(name, params_by_stage[3], held, mc))
        cond["stage_II_only"].append(scorer.trials(name, params_by_stage[2], held, mc))
        cond["untrained"].append(scorer.trials(name, params_by_stage[0], held, mc))
        cond["shuffled_labels"].append(scorer.trials(name, npar, held, mc))
        per_fold.append({"held_out": fold_name(fold), **{m: float(got[m].mean()) for m in MEASURES}})
    ps = {c: per_seed(v) for c, v in cond.items()}
    out = {"per_seed": {c: {m: np.round(v, 6).tolist() for m, v in d.items()} for c, d in ps.items()},
           "intervals": {c: {m: stats.t_interval(v) for m, v in d.items()} for c, d in ps.items()},
           "tests": {f"held_out_vs_{n}": {m: stats.paired_test(ps["held_out"][m], ps[n][m]) for m in MEASURES}
                     for n in NULLS + ("vision_only", "language_only")},
           "folds": per_fold}
    out["verdict"] = {m: bool(all(stats.beats(out["tests"][f"held_out_vs_{n}"][m], +1) for n in NULLS))
                      for m in MEASURES}
    return out


def whole_run(name, scorer, mc, params_by_stage, stages):
    ds = scorer.dataset
    seqs, abstract, basic = stage_sequences(ds, (2, 3)), stage_sequences(ds, (3,)), stage_sequences(ds, (2,))
    per = {"after_III_all": scorer.trials(name, params_by_stage[3], seqs, mc)["command"].mean(1),
           "after_III_abstract": scorer.trials(name, params_by_stage[3], abstract, mc)["command"].mean(1),
           "after_III_basic": scorer.trials(name, params_by_stage[3], basic, mc)["command"].mean(1),
           "after_II_basic": scorer.trials(name, params_by_stage[2], basic, mc)["command"].mean(1)}
    rec = [{"converged": int(np.sum(r.converged)), "networks": int(len(r.converged)),
            "epochs_median": float(np.median(r.epochs)), "epochs_max": int(np.max(r.epochs))} for r in stages]
    return {"per_seed": {k: np.round(v, 6).tolist() for k, v in per.items()},
            "intervals": {k: stats.t_interval(v) for k, v in per.items()}, "stages": rec}


def run_model(name, dataset, config, mc, splits, max_epochs, fold_epochs, out_dir, log=print, command=None):
    lower, upper = normalisation_limits(dataset, config)
    scorer = Scorer(dataset, config, lower, upper)
    t0 = time.perf_counter()
    by_stage, stages, secs = full_run(name, dataset, config, mc, lower, upper, max_epochs,
                                      out_dir / "runs" / label(name, mc))
    log(f"{label(name, mc)}: full run {config.seeds} seeds in {secs:.0f} s; converged per stage "
        + ", ".join(f"{int(np.sum(r.converged))}/{len(r.converged)}" for r in stages))
    result = {"model": name, "label": label(name, mc), "model_config": mc, "config": config.to_dict(),
              "command": command or "python -m grounding_lab.compose " + " ".join(sys.argv[1:]),
              "data": str(config.data_path) + (f" grown to {dataset['grown_from']['tools']} tools (grounding_lab.grown)"
                                               if "grown_from" in dataset else ""),
              "lexicon_sha256": dataset["lexicon_sha256"],
              "n_params": models.n_params(by_stage[0]), "tools_per_abstract_word": tools_per_abstract_word(dataset),
              "chance": chance(dataset), "max_epochs": max_epochs or config.max_epochs,
              "fold_max_epochs": fold_epochs or config.max_epochs, "full_run_seconds": secs,
              "full_run": whole_run(name, scorer, mc, by_stage, stages), "splits": {}}
    for split in splits:
        reason, folds = split_folds(dataset, split)
        if reason:
            result["splits"][split] = {"applicable": False, "reason": reason}
            continue
        t = time.perf_counter()
        fold_params, r = train_split(name, dataset, config, mc, by_stage[2], folds, lower, upper, fold_epochs)
        null_params, rn = train_split(name, dataset, config, mc, by_stage[2], folds, lower, upper, fold_epochs,
                                      shuffle=True)
        ev = evaluate_split(name, scorer, mc, by_stage, folds, fold_params, null_params)
        ev.update(applicable=True, folds_n=len(folds), seconds=time.perf_counter() - t,
                  stage_III={"converged": int(np.sum(r.converged)), "networks": int(len(r.converged)),
                             "epochs_median": float(np.median(r.epochs)), "epochs_max": int(np.max(r.epochs)),
                             "cap": int(fold_epochs or config.max_epochs)},
                  null_stage_III={"converged": int(np.sum(rn.converged)), "networks": int(len(rn.converged))})
        result["splits"][split] = ev
        i = ev["intervals"]
        log(f"{label(name, mc)} {split}: {len(folds)} folds in {ev['seconds']:.0f} s; held out command "
            f"{i['held_out']['command']['mean']:.3f} class {i['held_out']['class']['mean']:.3f} pair "
            f"{i['held_out']['pair']['mean']:.3f}; null II {i['stage_II_only']['command']['mean']:.3f}, shuffled "
            f"{i['shuffled_labels']['command']['mean']:.3f}; converged {ev['stage_III']['converged']}/"
            f"{ev['stage_III']['networks']}")
    result["seconds"] = time.perf_counter() - t0
    # wall times are only comparable at a like load: say what the machine was doing
    result["machine"] = {"cores": os.cpu_count(), "load_1min_at_end": round(os.getloadavg()[0], 1)}
    return result


def tools_per_abstract_word(dataset):
    """The most tools any abstract word is heard with (the x axis of the report's figure), from the
    stage III commands (a grown lexicon's tools share the recorded actions)."""
    heard = {}
    for s in dataset["sequences"]:
        if s["stage"] == 3:
            heard.setdefault(s["action_word"], set()).add(s["object_word"])
    return max(len(t) for t in heard.values())


def chance(dataset):
    """Command accuracy of a movement drawn at random among the recorded ones: right among all
    actions (the class rule then holds too)."""
    return 1.0 / len(dataset["lexicon"]["actions"])


def label(name, mc):
    """The family's name, with each setting that differs from its defaults: jordan at another hidden
    size than the reference's 13 is `jordan_h30` (the size-matched control), transfer with a larger
    generator `transfer_h40`."""
    defaults = models.get(name).DEFAULTS
    parts = [name] + [f"h{v}" if k == "hidden" else f"{k}{v}" for k, v in mc.items() if defaults.get(k) != v]
    return "_".join(parts)


def parse_model(item):
    """'transfer:hidden=40' -> ('transfer', {'hidden': 40}); numbers are read as numbers."""
    name, _, settings = item.partition(":")
    overrides = {}
    for pair in filter(None, settings.split(";")):
        k, eq, v = pair.partition("=")
        if not eq:
            raise ValueError(f"model setting {pair!r} of {item!r} is not KEY=VALUE")
        try:
            overrides[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            raise ValueError(f"model setting {pair!r} of {item!r}: {v!r} is not a number") from None
    return name.strip(), overrides


def model_list(spec, layout, dataset, config):
    """'jordan,transfer,transfer:hidden=40,mtrnn,jordan_matched' -> [(name, model_config)] (NAME:KEY=VALUE
    sets a family's own setting, several joined by ';'); jordan_matched: jordan at the hidden size whose
    parameter count is nearest the largest other model's."""
    out, sizes = [], {}
    for item in spec.split(","):
        if item == "jordan_matched":
            continue
        name, overrides = parse_model(item)
        mc = models.model_config(name, overrides, config=config)
        out.append((name, mc))
        sizes[label(name, mc)] = models.n_params(models.get(name).init(
            config, mc, layout, [0], torch.float64, dataset=dataset, lower=np.zeros(layout.n_joint),
            upper=np.ones(layout.n_joint)))
    if "jordan_matched" in spec.split(","):
        h = models.get(models.REFERENCE).hidden_matching(layout, max(sizes.values()))
        out.append((models.REFERENCE, dict(models.model_config(models.REFERENCE, config=config), hidden=h)))
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description="every model family on held-out abstract commands, nulls on the same "
                                "trials, paired tests over seeds -> OUT/<model>.json")
    p.add_argument("--data", default="data/dataset_many_to_many.json")
    p.add_argument("--models", default="jordan,transfer,transfer:hidden=40,mtrnn,jordan_matched",
                   help="families, comma-separated; NAME:KEY=VALUE sets one of its own settings (transfer:hidden=40)")
    p.add_argument("--out", required=True)
    p.add_argument("--seeds", type=int, default=25)
    p.add_argument("--splits", default="loo,tool_pairs")
    p.add_argument("--max-epochs", type=int, help="full run's cap per stage (default: the preset's 10,000)")
    p.add_argument("--fold-epochs", type=int, help="held-out folds' stage III cap (default: the preset's)")
    p.add_argument("--quick", action="store_true", help="CI size: 3 seeds, 300 epochs")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--grow", type=int, help="grow the data set's lexicon to this many tools (grounding_lab.grown: "
                   "the recorded actions, new tools that look unlike the others)")
    p.add_argument("--only", help="only this model (its label); the sweep's tasks are runs of it")
    p.add_argument("--command", help=argparse.SUPPRESS)       # the user's command line, as a task records it
    sweep.add_ray_options(p)
    a = p.parse_args(argv)
    torch.set_num_threads(a.threads)
    torch.set_flush_denormal(True)
    seeds, cap, fcap = (3, 300, 300) if a.quick else (a.seeds, a.max_epochs, a.fold_epochs)
    config = get_preset("default", data_path=a.data, seeds=seeds, max_epochs=cap, num_threads=a.threads)
    dataset = load_dataset(a.data)
    if a.grow:
        from .grown import grown
        dataset = grown(dataset, a.grow)
    try:
        chosen = model_list(a.models, Layout.of(dataset), dataset, config)
    except ValueError as e:
        p.error(f"--models: {e}")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", flush=True)
    if a.only is None:
        # one Ray task per model (grounding_lab.sweep), each this command with --only
        command = "python -m grounding_lab.compose " + " ".join(sweep.without_ray_options(
            sys.argv[1:] if argv is None else argv))
        return sweep_models(a, [label(n, mc) for n, mc in chosen], out, log, command)
    if a.only not in [label(n, mc) for n, mc in chosen]:
        p.error(f"--only {a.only}: not one of --models ({', '.join(label(n, mc) for n, mc in chosen)})")
    for name, mc in chosen:
        if label(name, mc) != a.only:
            continue
        r = run_model(name, dataset, models.config_for(config, mc), mc, a.splits.split(","), cap, fcap, out, log,
                      a.command)
        (out / f"{label(name, mc)}.json").write_text(json.dumps(r, indent=1))
        log(f"wrote {out / (label(name, mc) + '.json')}")
    return 0


def sweep_models(a, labels, out, log, command):
    """Every model of --models as one task of a sweep (on a local Ray, or a cluster with --address)."""
    same = ["--data", a.data, "--models", a.models, "--seeds", str(a.seeds), "--splits", a.splits,
            "--threads", str(a.threads)]
    for flag, value in (("--max-epochs", a.max_epochs), ("--fold-epochs", a.fold_epochs), ("--grow", a.grow)):
        if value is not None:
            same += [flag, str(value)]
    same += ["--quick"] if a.quick else []
    tasks = [sweep.Task(name, "grounding_lab.compose", (*same, "--out", sweep.sweep_task.OUT, "--only", name,
                                                        "--command", command), (a.data,)) for name in labels]
    try:
        sweep.run(tasks, out, a.address, a.workers, log)
    except sweep.SweepStopped:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
