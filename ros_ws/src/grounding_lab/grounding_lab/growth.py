"""Cost against lexicon size: 12, 24 and 48 tools.

    python -m grounding_lab.growth --out DIR [--quick] [--sizes 12,24,48]

Each size is a synthetic lexicon (one action per tool, half iterative, Table-1-style
targets on a grid around home, tools distinct by size x colour x shape) turned into a data
set by grounding_lab.synthetic (the simulator's recording is one IK path and one recording
per action, so its cost grows linearly; its measured time for the 12-action lexicon is in
docs/dataset.md). Per size: dataset seconds, training seconds and seed-epochs per second
(fixed epoch budget, the default preset's rule otherwise), evaluation seconds, and the
closed-loop accuracy after stage III with a 95% interval over seeds.

Complexity (written down in results/generalisation/report.md): with M tools (M actions,
M + 2 action words) the layout's widths are O(M) and a stage has O(M) sequences, so one
epoch costs O(M * T * H * M) = O(M^2) at a fixed hidden size H; evaluation runs O(M)
commands against O(M) targets by DTW, also O(M^2); the data set is O(M).
"""
import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from . import fused, measures, stats
from .config import get_preset
from .data import Layout, normalisation_limits, stage_sequences
from .evaluate import Run
from .stages import train_stages
from .synthetic import make_dataset
from .trainer import seed_list

SIZES = (12, 24, 48)
QUICK = {"seeds": 2, "max_epochs": 100}
FULL = {"seeds": 5, "max_epochs": 500}       # a fixed budget: the cost, not convergence, is measured
COLOURS = {"red": [1, 0, 0], "green": [0, 1, 0], "blue": [0, 0, 1], "yellow": [1, 1, 0],
           "magenta": [1, 0, 1], "cyan": [0, 1, 1], "white": [1, 1, 1]}


def synthetic_lexicon(base, n_tools):
    """A lexicon of n_tools tools and actions on the base lexicon's frame, home and shapes."""
    shapes = base["shapes"]
    looks = [(size, colour, shape) for shape in shapes for colour in COLOURS for size in ("small", "big")]
    if n_tools > len(looks):
        raise ValueError(f"{n_tools} tools: only {len(looks)} distinct looks")
    home = np.array(base["home"])
    half = n_tools // 2
    tools, actions = [], []
    for i in range(n_tools):
        iterative = i < half
        k = i if iterative else i - half
        # targets on a small grid around home, different per class member
        offset = np.array([0.03 + 0.02 * (k % 3), 0.02 * ((k // 3) % 4) - 0.03, 0.02 * (k // 12)])
        size, colour, shape = looks[i * (len(looks) // n_tools)]
        tools.append({"name": f"TOOL{i}", "size": size, "colour": colour, "shape": shape,
                      "parts": [{"box": [0.05, 0.02, 0.01], "at": [0.0, 0.0]}]})
        actions.append({"name": f"ACT{i}", "target": np.round(home + offset * (1 if iterative else -1), 3).tolist(),
                        "iterative": iterative, "abstract": "USE" if iterative else "MAKE", "tool": f"TOOL{i}"})
    return dict(base, colours={c: {"code": v, "rgb": [float(x) for x in v]} for c, v in COLOURS.items()},
                tools=tools, actions=actions, description=f"synthetic, {n_tools} tools (grounding_lab.growth)")


def measure(n_tools, base, size, log):
    from .generalisation import pin_fused_libraries
    pin_fused_libraries()
    from icub_sim.lexicon import parse_lexicon
    t = time.perf_counter()
    lexicon = synthetic_lexicon(base, n_tools)
    parse_lexicon(lexicon, source=f"synthetic {n_tools}")         # the rules hold
    dataset = make_dataset(lexicon)
    t_data = time.perf_counter() - t
    config = get_preset("default", **size)
    lower, upper = normalisation_limits(dataset, config)
    if fused.available(Layout.of(dataset)):    # compile this layout's trainer before the clock starts
        log(f"{n_tools} tools: fused trainer built for the layout")
    t = time.perf_counter()
    results = train_stages(dataset, config, lower, upper)
    t_train = time.perf_counter() - t
    seed_epochs = int(sum(r.epochs.sum() for r in results))
    blob = {"config": config.to_dict(), "normalisation": {"lower": lower.tolist(), "upper": upper.tolist()},
            "seeds": seed_list(config), "best_seed": seed_list(config)[0],
            "stages": [{"w_in": r.w_in.double(), "w_out": r.w_out.double()} for r in results]}
    run = Run(None, blob=blob, dataset=dataset)
    t = time.perf_counter()
    acc, _, _, _ = measures.accuracy(run, 3, stage_sequences(dataset, (2, 3)))
    t_eval = time.perf_counter() - t
    lay = Layout.of(dataset)
    out = {"tools": n_tools, "actions": len(lexicon["actions"]), "inputs": lay.n_in, "outputs": lay.n_out,
           "sequences_stage_III": len(stage_sequences(dataset, config.stage_sets[2])),
           "dataset_seconds": t_data, "train_seconds": t_train, "seed_epochs": seed_epochs,
           "seed_epochs_per_second": seed_epochs / t_train, "eval_seconds": t_eval,
           "accuracy_after_III": stats.t_interval(acc), "accuracy_per_seed": np.round(acc, 6).tolist(),
           "chance": 1 / len(lexicon["actions"])}
    log(f"{n_tools} tools: data {t_data:.2f} s, train {t_train:.0f} s ({out['seed_epochs_per_second']:.0f} "
        f"seed-epochs/s), eval {t_eval:.1f} s, accuracy {acc.mean():.3f}")
    return out


def plot(points, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    m = np.array([p["tools"] for p in points], float)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    per_epoch = np.array([p["train_seconds"] / max(p["seed_epochs"], 1) for p in points]) * 1e3
    for ax, (label, ys) in zip(axes[:2], (("training ms per seed-epoch", per_epoch),
                                           ("evaluation s (all commands, all seeds)",
                                            np.array([p["eval_seconds"] for p in points])))):
        ax.loglog(m, ys, "o-", label="measured")
        ax.loglog(m, ys[0] * (m / m[0]) ** 2, "k--", label="O(M^2) from the smallest")
        ax.loglog(m, ys[0] * (m / m[0]), "k:", label="O(M)")
        ax.set_xlabel("tools M")
        ax.set_title(label)
        ax.legend(fontsize=8)
    acc = [p["accuracy_after_III"] for p in points]
    axes[2].errorbar(m, [a["mean"] for a in acc], yerr=[[a["mean"] - a["ci95"][0] for a in acc],
                                                        [a["ci95"][1] - a["mean"] for a in acc]], fmt="o-",
                     capsize=4, label="closed-loop accuracy after III")
    axes[2].plot(m, [p["chance"] for p in points], "k:", label="chance")
    axes[2].set_xscale("log")
    axes[2].set_xlabel("tools M")
    axes[2].set_ylim(0, 1)
    axes[2].set_title("accuracy (fixed epoch budget), 95% t-interval")
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tool_counts(text):
    """--sizes: whole numbers, comma-separated (argparse says which it is not)."""
    try:
        counts = [int(n) for n in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"tool counts are whole numbers, comma-separated, not {text!r}") from None
    if any(n < 1 for n in counts):
        raise argparse.ArgumentTypeError(f"tool counts are at least 1, not {text!r}")
    return counts


def main(argv=None):
    p = argparse.ArgumentParser(description="Dataset, training and evaluation cost and accuracy against lexicon "
                                "size (synthetic lexicons) -> OUT/growth.json, OUT/growth.png")
    p.add_argument("--out", required=True)
    p.add_argument("--quick", action="store_true", help="CI size: 2 seeds, 100 epochs per stage")
    p.add_argument("--sizes", default=",".join(map(str, SIZES)), type=tool_counts,
                   help="tool counts, comma-separated")
    p.add_argument("--lexicon", default="data/lexicon.json", help="base lexicon (home, frame, shapes)")
    p.add_argument("--seeds", type=int)
    p.add_argument("--max-epochs", type=int, help="epochs per stage (a fixed budget)")
    a = p.parse_args(argv)
    torch.set_flush_denormal(True)
    t0 = time.perf_counter()
    log = lambda msg: print(f"[{time.perf_counter() - t0:6.0f} s] {msg}", flush=True)
    try:
        base = json.loads(Path(a.lexicon).read_text())
    except (OSError, ValueError) as e:
        p.exit(2, f"{p.prog}: lexicon file {a.lexicon}: {e}\n")
    size = dict(QUICK if a.quick else FULL)
    size.update({k: v for k, v in (("seeds", a.seeds), ("max_epochs", a.max_epochs)) if v})
    points = [measure(n, base, size, log) for n in a.sizes]
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    r = {"seeds": size["seeds"], "max_epochs_per_stage": size["max_epochs"],
         "config": replace(get_preset("default"), **size).to_dict(), "points": points,
         "complexity": __doc__.split("Complexity")[1].split(":", 1)[1].strip().replace("\n", " ")}
    (out / "growth.json").write_text(json.dumps(r, indent=1))
    plot(points, out / "growth.png")
    log(f"wrote {out / 'growth.json'} and {out / 'growth.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
