"""Combine per-preset evaluations into results/report.md and results/metrics.json.

  python -m grounding_lab.summary OUT default paper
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


def paper_comparison(preset, ev):
    """Sentences that set this run's numbers beside the paper's Figs. 4-9, decided by the numbers."""
    f4, f7 = ev["fig4"], ev["fig7"]
    d = lambda f, k: f[k]["diagonal_is_row_min_of_mean"]
    acc = ev["accuracy"]
    c2, c3 = acc["after_II"]["closed_loop"]["both"], acc["after_III"]["closed_loop"]["both"]
    inc = ev["incompatible"]
    hid = {k: v["hidden_nearest_is_seen_object_command"] for k, v in inc.items()}
    hid_min = min(x["mean"] for v in hid.values() for x in v.values())
    seen = {k: v["follows_seen_object"]["mean"] for k, v in inc.items()}
    word = {k: v["follows_word"]["mean"] for k, v in inc.items()}
    p9 = ev["fig9"]
    agree = lambda ok: "**agrees**" if ok else "**differs**"
    return [
        f"**{preset}**", "",
        f"- Fig. 4 (after II): the diagonal is the nearest target for {d(f4, 'iterative')}/6 iterative and "
        f"{d(f4, 'non_iterative')}/6 non-iterative commands (mean over seeds); the paper: 5/6 (PAINT nearest CUT) and 6/6. "
        f"{agree(d(f4, 'iterative') >= 5 and d(f4, 'non_iterative') == 6)}.",
        f"- Fig. 7 (after III): {d(f7, 'iterative')}/6 and {d(f7, 'non_iterative')}/6; the paper: 6/6 and 6/6. "
        f"{agree(d(f7, 'iterative') == 6 and d(f7, 'non_iterative') == 6)}.",
        f"- Stage III improves execution (paper Sect. 6.4.1): closed loop {pct(c2)} after II, {pct(c3)} after III. "
        f"{agree(c3 >= c2)}.",
        f"- Figs. 5, 6, 8 (incompatible noun/verb): the incompatible command's hidden state at T = 0, 5, 11 is nearest the "
        f"seen object's compatible command in at least {pct(hid_min)} of trials (the paper's dendrograms: they cluster "
        f"together): {agree(hid_min >= 0.8)}. The executed trajectory follows the seen object in {pct(min(seen.values()))}-"
        f"{pct(max(seen.values()))} of trials and the word in {pct(min(word.values()))}-{pct(max(word.values()))}, "
        "the rest are blends nearest to neither (the paper did not measure trajectories).",
        f"- Fig. 9: a basic command's and its abstract counterpart's hidden trajectories are "
        f"{p9['ratio_same_over_different_per_seed_median']:.2f} times as far apart as different actions' (median over seeds); "
        f"the paper: II and III activations almost fully overlap. "
        f"{agree(p9['ratio_same_over_different_per_seed_median'] < 0.5)} in direction, not fully overlapping.", ""]


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    out, presets = Path(argv[0]), argv[1:]
    combined, comparison = {}, []
    for p in presets:
        ev = json.loads((out / p / "evaluation.json").read_text())
        tr = json.loads((out / p / "metrics.json").read_text())
        combined[p] = headline(ev, tr)
        comparison += paper_comparison(p, ev)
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
    L += ["", "## Against the paper (Figs. 4-9)", ""] + comparison + [
        "Choices behind each preset and the discussion of the differences: `docs/network.md`.", ""]
    (out / "report.md").write_text("\n".join(L))


if __name__ == "__main__":
    main()
