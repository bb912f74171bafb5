"""grounding_train: three-stage training of all seeds at once, then checkpoints + metrics.json.

  grounding_train --preset default --seeds 25 --out runs/NAME [--data PATH]
"""
import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from . import checkpoint, provenance, scoring
from .config import PRESETS, get_preset
from .data import DatasetError, load_dataset, normalisation_limits, stage_sequences
from .patterns import build_patterns
from .stages import train_stages
from .trainer import seed_list

SHIPPED_SEED_CRITERION = ("the lowest training MSE after stage III (over the outputs that carry an error, "
                          "the quantity Algorithm 5.1 minimises); no reported figure uses it")


def shipped_seed(results, seeds):
    """The seed that ships (best.pt): chosen on the training error, which none of the
    evaluation's figures (closed-loop DTW accuracy, incompatible tests, hidden states) use,
    so the shipped seed's figures are not selected on the figures themselves."""
    return seeds[int(np.argmin(results[-1].mse_end))]


def summarise_stage(r):
    ep = r.epochs[r.converged]
    return {"seeds_converged": int(r.converged.sum()), "seeds": int(len(r.converged)),
            "epochs_median": float(np.median(r.epochs)), "epochs_min": int(r.epochs.min()),
            "epochs_max": int(r.epochs.max()),
            "converged_epochs_median": float(np.median(ep)) if len(ep) else None,
            "mse_start_median": float(np.median(r.mse_start)), "mse_end_median": float(np.median(r.mse_end)),
            "motor_mse_end_median": float(np.median(r.motor_mse_end))}


def stage_blob(r):
    return {"w_in": r.w_in.to(torch.float64), "w_out": r.w_out.to(torch.float64),
            "epochs": r.epochs.tolist(), "converged": r.converged.tolist(),
            "mse_start": r.mse_start.tolist(), "mse_end": r.mse_end.tolist(),
            "motor_mse_end": r.motor_mse_end.tolist(), "curve": torch.tensor(r.curve)}


def train_run(config, out, max_epochs=None, show_progress=True, dataset=None, prior=None, **train_kwargs):
    """Train and save a run folder. dataset: train on this dict instead of the config's file;
    prior: StageResults of stage I to start from (training then runs stages II and III only);
    train_kwargs: stages.train_stages's group_datasets / group_of (the shuffled-label null)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dataset = load_dataset(config.data_path) if dataset is None else dataset
    lower, upper = normalisation_limits(dataset, config)
    total = 3 * (config.max_epochs if max_epochs is None else max_epochs)
    bar = tqdm(total=total, unit="ep", disable=not show_progress, desc="training", mininterval=1.0)
    state = {"stage": 1, "done": 0}

    def progress(stage, n, active):
        if stage != state["stage"]:              # jump over the epochs a finished stage skipped
            bar.update(total // 3 * (stage - 1) - bar.n)
            state["stage"] = stage
        state["done"] += n
        if state["done"] % 50 == 0:
            bar.update(50)
            bar.set_postfix(stage=stage, active_seeds=active, refresh=False)

    t0 = time.perf_counter()
    if prior is None:
        results = train_stages(dataset, config, lower, upper, progress, max_epochs, **train_kwargs)
    else:
        start = (prior[-1].w_in, prior[-1].w_out)
        results = list(prior) + train_stages(dataset, config, lower, upper, progress, max_epochs, start,
                                             first_stage=len(prior) + 1, **train_kwargs)
    seconds = time.perf_counter() - t0
    bar.update(total - bar.n)
    bar.close()

    # Closed-loop accuracy after II (stage II commands) and after III (every command), for the record.
    acc, margin = {}, None
    for stage, stages in ((2, (2,)), (3, (2, 3))):
        pats = build_patterns(dataset, stage_sequences(dataset, stages), config, lower, upper)
        r = results[stage - 1]
        acc[stage], scores = scoring.closed_loop_accuracy(r.w_in.double(), r.w_out.double(), pats, dataset,
                                                          lower, upper)
        margin = scores["margin"]          # after III, over every command
    seeds = seed_list(config)
    best = shipped_seed(results, seeds)

    stages = [stage_blob(r) for r in results]
    checkpoint.save(out / "checkpoint.pt", config, dataset, lower, upper, stages, seeds, best)
    k = seeds.index(best)
    best_stages = [dict(s, w_in=s["w_in"][k:k + 1], w_out=s["w_out"][k:k + 1]) for s in stages]
    checkpoint.save(out / "best.pt", config, dataset, lower, upper, best_stages, [best], best)
    seed_epochs = int(sum(r.epochs.sum() for r in results))
    metrics = {
        "config": config.to_dict(), "data": str(config.data_path), "provenance": provenance.of(config),
        "synthetic_data": bool(dataset.get("synthetic", False)),
        "train_seconds": seconds, "seed_epochs": seed_epochs,
        "seed_epochs_per_s": seed_epochs / seconds if seconds > 0 else None,
        "stages": {str(i + 1): summarise_stage(r) for i, r in enumerate(results)},
        "closed_loop_accuracy_per_seed": {str(s): acc[s].tolist() for s in acc},
        "closed_loop_accuracy_mean": {str(s): float(acc[s].mean()) for s in acc},
        "best_seed": best, "best_seed_criterion": SHIPPED_SEED_CRITERION, "seeds": seeds,
        "closed_loop_worst_margin_per_seed": np.round(margin, 4).tolist(),
    }
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    metrics["_results"] = results
    return metrics


def held_out_dataset(dataset, commands):
    """The dataset without the stage II/III sequences of these commands ("USE KNIFE"), which the
    network then never hears; the lexicon, words and features stay, so the checkpoint is for the
    same lexicon."""
    wanted = {" ".join(c.upper().split()) for c in commands}
    names = {f"{s['action_word']} {s['object_word']}" for s in dataset["sequences"] if s["stage"] > 1}
    unknown = wanted - names
    if unknown:
        raise ValueError(f"--hold-out: no command {sorted(unknown)} in the dataset (its commands: e.g. "
                         f"{sorted(names)[:3]})")
    keep = [s for s in dataset["sequences"]
            if s["stage"] == 1 or f"{s['action_word']} {s['object_word']}" not in wanted]
    return dict(dataset, sequences=keep)


def train_model_run(config, out, model, model_config=None, dataset=None, hold_out=()):
    """Any model family of grounding_lab.models through stages I-III for every seed: checkpoint.pt
    and best.pt carrying the model's name and configuration, metrics.json. hold_out: commands
    never trained ("USE KNIFE"); metrics.json then holds their closed-loop figures per seed."""
    from . import compose, models
    out = Path(out)
    full = load_dataset(config.data_path) if dataset is None else dataset
    dataset = held_out_dataset(full, hold_out) if hold_out else full
    lower, upper = normalisation_limits(full, config)
    mc = models.model_config(model, model_config, config)
    config = models.config_for(config, mc)
    by_stage, stages, seconds = compose.full_run(model, dataset, config, mc, lower, upper, None, out,
                                                 extra={"held_out": sorted(hold_out)} if hold_out else None)
    scorer = compose.Scorer(dataset, config, lower, upper)
    fig = compose.whole_run(model, scorer, mc, by_stage, stages)
    seeds = seed_list(config)
    metrics = {"model": model, "model_config": mc, "n_params": models.n_params(by_stage[0]),
               "config": config.to_dict(), "data": str(config.data_path), "train_seconds": seconds,
               "stages": {str(i + 1): s for i, s in enumerate(fig["stages"])},
               "closed_loop_accuracy_per_seed": fig["per_seed"],
               "closed_loop_accuracy_mean": {k: v["mean"] for k, v in fig["intervals"].items()},
               "best_seed": seeds[int(np.argmin(stages[-1].mse_end))], "best_seed_criterion": SHIPPED_SEED_CRITERION,
               "seeds": seeds}
    if hold_out:
        scorer = compose.Scorer(full, config, lower, upper)
        wanted = {" ".join(c.upper().split()) for c in hold_out}
        seqs = [s for s in full["sequences"] if s["stage"] > 1 and f"{s['action_word']} {s['object_word']}" in wanted]
        got = scorer.trials(model, by_stage[3], seqs, mc)
        metrics["held_out"] = {"commands": sorted(wanted),
                               **{m: v.mean(1).tolist() for m, v in got.items()},
                               "best_seed_command": got["command"][seeds.index(metrics["best_seed"])].tolist()}
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    return metrics


def main(argv=None):
    p = argparse.ArgumentParser(description="Train the Jordan P-RNN through stages I-III for many seeds at once.")
    p.add_argument("--preset", default="default", choices=sorted(PRESETS))
    p.add_argument("--seeds", type=int, help="number of seeds (default: the preset's, 25)")
    p.add_argument("--first-seed", type=int)
    p.add_argument("--out", required=True, help="run folder, e.g. runs/NAME")
    p.add_argument("--data", help="dataset file (default data/dataset_v1.json)")
    p.add_argument("--max-epochs", type=int, help="epoch cap per stage (default 10000)")
    p.add_argument("--threads", type=int, help="torch threads (default 1: faster for this tiny net)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--device", choices=("cpu", "cuda"), help="cuda: the torch engine on the GPU (default cpu)")
    p.add_argument("--model", default="jordan", help="model family (grounding_lab.models: jordan, transfer, "
                   "mtrnn; docs/models.md); default jordan, the paper's network")
    p.add_argument("--model-config", default=None, help="JSON object of the model's own settings, e.g. "
                   "'{\"hidden\": 30}' (each family's DEFAULTS)")
    p.add_argument("--hold-out", action="append", default=[], metavar="COMMAND",
                   help="a command never trained, e.g. 'USE KNIFE' (repeatable); metrics.json gives its figures")
    a = p.parse_args(argv)
    if a.device == "cuda":
        import torch
        if not torch.cuda.is_available():
            p.exit(2, "grounding_train: --device cuda, but torch sees no CUDA device\n")
    config = get_preset(a.preset, seeds=a.seeds, first_seed=a.first_seed, data_path=a.data,
                        max_epochs=a.max_epochs, num_threads=a.threads, device=a.device)
    from . import models
    if a.model not in models.FAMILIES:
        p.error(f"--model: unknown model {a.model!r}; choose one of {', '.join(sorted(models.FAMILIES))}")
    try:
        mc = json.loads(a.model_config) if a.model_config else None
        if not models.trait(a.model, "PAPER_FORMAT") or mc or a.hold_out:
            m = train_model_run(config, a.out, a.model, mc, hold_out=a.hold_out)
            print(f"{a.model} ({m['n_params']} parameters): closed-loop accuracy " + ", ".join(
                f"{k} {v:.3f}" for k, v in m["closed_loop_accuracy_mean"].items()) +
                "; converged per stage " + ", ".join(f"{s['converged']}/{s['networks']}" for s in m["stages"].values())
                + f"; best seed {m['best_seed']} -> {a.out}")
            return
        m = train_run(config, a.out, show_progress=not a.quiet)
    except (DatasetError, ValueError) as e:
        p.exit(2, f"grounding_train: {e}\n")
    for s, v in m["stages"].items():
        print(f"stage {s}: {v['seeds_converged']}/{v['seeds']} converged, epochs median {v['epochs_median']:.0f} "
              f"[{v['epochs_min']}, {v['epochs_max']}], MSE {v['mse_end_median']:.2e}")
    print(f"closed-loop nearest-target accuracy: after II {m['closed_loop_accuracy_mean']['2']:.3f}, "
          f"after III {m['closed_loop_accuracy_mean']['3']:.3f}; best seed {m['best_seed']}")
    print(f"{m['seed_epochs']} seed-epochs in {m['train_seconds']:.1f} s ({m['seed_epochs_per_s']:.0f}/s) -> {a.out}")


if __name__ == "__main__":
    main()
