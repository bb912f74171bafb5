"""Combine per-preset evaluations into results/report.md and results/metrics.json.

  python -m grounding_net.summary OUT default paper
"""
import json
import sys
from pathlib import Path

from .report import ci, pct

TARGETS = {"after_II": 0.92, "after_III": 0.95}


def headline(ev, tr):
    acc = ev["accuracy"]
    return {
        "closed_loop_accuracy": {k: acc[k]["closed_loop"]["both"] for k in acc},
        "open_loop_accuracy": {k: acc[k]["open_loop"]["both"] for k in acc},
        "closed_loop_among_class": {k: acc[k]["closed_loop"]["among_class"] for k in acc},
        "closed_loop_among_all": {k: acc[k]["closed_loop"]["among_all"] for k in acc},
        "targets_met": {k: acc[k]["closed_loop"]["both"] >= t for k, t in TARGETS.items()},
        "word_accuracy": {k: acc[k]["closed_loop"]["words"] for k in acc},
        "convergence": ev["convergence"],
        "incompatible_follows_seen_object": {k: v["follows_seen_object"] for k, v in ev["incompatible"].items()},
        "incompatible_follows_word": {k: v["follows_word"] for k, v in ev["incompatible"].items()},
        "pca_explained_variance_3pc": ev["fig9"]["explained_variance_3pc"],
        "best_seed": ev["best_seed"], "seeds": ev["seeds"],
        "train_seconds": tr["train_seconds"], "seed_epochs_per_s": tr["seed_epochs_per_s"],
        "data": ev["data"], "synthetic_data": ev["synthetic_data"],
    }


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out, presets = Path(argv[0]), argv[1:]
    combined = {}
    for p in presets:
        ev = json.loads((out / p / "evaluation.json").read_text())
        tr = json.loads((out / p / "metrics.json").read_text())
        combined[p] = headline(ev, tr)
    (out / "metrics.json").write_text(json.dumps(combined, indent=2))
    L = ["# Results: Jordan P-RNN grounding USE / MAKE", "",
         "Produced by `scripts/reproduce.sh`. Per-preset reports with every figure: "
         + ", ".join(f"[{p}]({p}/report.md)" for p in presets) + ". Numbers: `metrics.json`.", "",
         "Nearest-target accuracy = share of seed x command trials whose produced joint trajectory is nearest by "
         "DTW to its own target among the 6 of its class and among all 12. Closed loop = the net's own motor "
         "output fed back as proprioception (how the robot runs it). Targets: >= 92% after II, >= 95% after III.", "",
         "| preset | seeds | closed loop after II | after III | open loop after II | after III | targets met | train s |",
         "|---|---|---|---|---|---|---|---|"]
    for p, h in combined.items():
        c, o = h["closed_loop_accuracy"], h["open_loop_accuracy"]
        met = "yes" if all(h["targets_met"].values()) else "no"
        L.append(f"| {p} | {h['seeds']} | {pct(c['after_II'])} | {pct(c['after_III'])} | {pct(o['after_II'])} | "
                 f"{pct(o['after_III'])} | {met} | {h['train_seconds']:.0f} |")
    L += ["", "| preset | stage | seeds converged | epochs median [min, max] |", "|---|---|---|---|"]
    for p, h in combined.items():
        for s, v in h["convergence"].items():
            L.append(f"| {p} | {s} | {v['seeds_converged']}/{v['seeds']} | {v['epochs_median']:.0f} [{v['epochs_min']}, {v['epochs_max']}] |")
    L += ["", "Incompatible conditions (share of trials following the seen object / the word, 95% interval over seeds):", "",
          "| preset | test | seen object | word |", "|---|---|---|---|"]
    for p, h in combined.items():
        for k in h["incompatible_follows_seen_object"]:
            L.append(f"| {p} | {k} | {ci(h['incompatible_follows_seen_object'][k])} | {ci(h['incompatible_follows_word'][k])} |")
    L += ["", "Word outputs (closed loop, arg-max correct over all steps):", "", "| preset | after | action word | object word |",
          "|---|---|---|---|"]
    for p, h in combined.items():
        for k, w in h["word_accuracy"].items():
            L.append(f"| {p} | {k[6:]} | {pct(w['action_word'])} | {pct(w['object_word'])} |")
    L += ["", "How these compare with the paper's Figs. 4-9 is discussed in `docs/network.md`.", ""]
    (out / "report.md").write_text("\n".join(L))


if __name__ == "__main__":
    main()
