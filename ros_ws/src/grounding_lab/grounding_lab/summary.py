"""results/report.md and results/metrics.json from evidence.json and the presets' evaluations.

  python -m grounding_lab.summary OUT default paper

The claims table comes first; every verdict in it is claims.verdict()'s, made from the
per-seed figures and paired tests in evidence.json. Nothing here decides a verdict.
"""
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import provenance
from .claims import AGREES
from .report import incompatible_example, pct

TARGETS = {"after_II": 0.92, "after_III": 0.95}
NULL_NAMES = {"untrained": "untrained", "stage_I_only": "stage I only", "shuffled_labels": "shuffled labels"}


@dataclass(frozen=True)
class Counts:
    """The counts the prose quotes, read from what was evaluated (so from the lexicon the runs
    were trained on, never the paper's): targets, per class, commands, incompatible trials,
    and the incompatible commands the evaluation built as examples."""
    targets: int
    iterative: int
    non_iterative: int
    stage_II: int
    stage_III: int
    trials: str
    examples: dict

    @classmethod
    def of_evaluation(cls, ev):
        """From a grounding_evaluate evaluation.json: the gray maps' rows (commands) and
        columns (targets), the incompatible tests' trial counts, the dendrograms' last label."""
        f4, f7 = ev["fig4"], ev["fig7"]
        commands = lambda f: len(f["iterative"]["rows"]) + len(f["non_iterative"]["rows"])
        trials = sorted({v["trials_per_seed"] for v in ev["incompatible"].values()})
        examples = {test: incompatible_example(ev, fig)
                    for test, fig in (("noun_after_II", "fig5"), ("verb_after_II", "fig6"), ("noun_after_III", "fig8"))}
        return cls(len(f4["iterative"]["cols"]) + len(f4["non_iterative"]["cols"]), len(f4["iterative"]["cols"]),
                   len(f4["non_iterative"]["cols"]), commands(f4), commands(f4) + commands(f7),
                   " or ".join(map(str, trials)), examples)


def fmt(x, unit):
    return pct(x) if unit == "share" else f"{x:.1f}" if unit == "count" else f"{x:.3f}"


def fmt_ci(d, unit="share"):
    lo, hi = d["ci95"]
    if unit == "share":                     # a share's interval stays within [0, 1]
        lo, hi = max(lo, 0.0), min(hi, 1.0)
    return f"{fmt(d['mean'], unit)} [{fmt(lo, unit)}, {fmt(hi, unit)}]"


def fmt_p(p):
    return f"{p:.2g}" if p >= 1e-3 else f"{p:.1e}"


def headline(ev, tr):
    acc = ev["accuracy"]
    return {
        "closed_loop_accuracy": {k: acc[k]["closed_loop"]["both"] for k in acc},
        "open_loop_accuracy": {k: acc[k]["open_loop"]["both"] for k in acc},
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


def claims_section(name, pe):
    L = [f"### {name} preset (stage I `{pe['config']['stage_one']}`, {len(pe['per_seed']['trained']['accuracy_after_II'])} seeds)",
         "", "| claim | the paper | trained mean [95% CI] | untrained | stage I only | shuffled labels | ablation "
         "(trained) | Wilcoxon vs untrained / stage I / shuffled: W, p | Holm threshold | verdict | native build / "
         "jittered joints |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in pe["claims"]:
        u = row["unit"]
        nulls = [fmt(row["nulls"][n]["mean"], u) if n in row["nulls"] else "-" for n in NULL_NAMES]
        tests = "; ".join(f"{row['tests'][n]['statistic']:.0f}, {fmt_p(row['tests'][n]['p'])}" for n in NULL_NAMES
                          if n in row["tests"])
        abl = "; ".join(f"{k.split('_accuracy')[0].replace('_', ' ')} {fmt_ci(v)}" for k, v in row["ablations"].items()) or "-"
        v = f"**{row['verdict']}**" if row["verdict"] == AGREES else row["verdict"]
        if row.get("fragile"):
            v += " (**fragile**)"
        L.append(f"| {row['claim']} | {row['paper']} | {fmt_ci(row['trained'], u)} | " + " | ".join(nulls)
                 + f" | {abl} | {tests} | {fmt_p(row['holm_threshold']) if 'holm_threshold' in row else '-'} | {v} | "
                 + perturbed_cell(row) + " |")
    return L + [""]


def perturbed_cell(row):
    """The claim's verdict (and worst p) under each perturbation, as the merge recorded it."""
    got = row.get("perturbed") or {}
    if not got:
        return "-"
    return " / ".join(f"{got[k]['verdict']} (p {fmt_p(got[k]['worst_p'])})" if k in got else "-"
                      for k in ("native", "jitter"))


def interval_rows(pe, keys, conditions=("trained", "untrained", "stage_I_only", "shuffled_labels"), unit="share"):
    rows = []
    for label, key in keys:
        cells = [fmt_ci(pe["intervals"][c][key], unit) for c in conditions]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return rows


ABLATIONS = [("all inputs", "accuracy_after_{s}"), ("language only (features silent)", "language_only_accuracy_after_{s}"),
             ("vision only (words silent)", "vision_only_accuracy_after_{s}"),
             ("both silent", "both_silent_accuracy_after_{s}"),
             ("words silent: word output names the seen tool's action", "words_silent_after_{s}_names_action"),
             ("words silent: ... its action or abstract word", "words_silent_after_{s}_names_action_or_abstract"),
             ("words silent: object word names the seen tool", "words_silent_after_{s}_names_tool")]

def trial_labels(n):
    """The incompatible tests' row labels, with the example commands of this lexicon."""
    return [(f"noun after II ({n.examples['noun_after_II']})", "noun_after_II"),
            (f"verb after II ({n.examples['verb_after_II']})", "verb_after_II"),
            (f"noun after III ({n.examples['noun_after_III']})", "noun_after_III"),
            ("clean conflict after II (both words another tool's command)", "conflict_after_II"),
            ("clean conflict after III (the abstract word and another tool)", "conflict_after_III")]


def evidence_sections(evd, n):
    P = evd["presets"]
    L = ["## Ablations (trained networks and nulls; mean over seeds [95% t-interval], closed loop)", "",
         f"Nearest-target accuracy (own target nearest among its class and among all {n.targets}; chance "
         f"{pct(evd['chance_accuracy'])}). After II: the {n.stage_II} stage II commands; after III: all {n.stage_III}. "
         "Word production: share of (command, step) whose arg-max "
         "word output is the one named, with the words silent and the tool in view.", ""]
    for name, pe in P.items():
        for s in ("II", "III"):
            L += [f"**{name}, after {s}**", "", "| inputs | trained | untrained | stage I only | shuffled labels |",
                  "|---|---|---|---|---|"]
            L += interval_rows(pe, [(lab, key.format(s=s)) for lab, key in ABLATIONS]) + [""]
    L += ["## Incompatible tests and the clean conflict (share of trials; mean [95% CI])", "",
          f"Every action-object pair, {n.trials} trials per seed and test. *seen*: the movement is nearest (DTW, among {n.targets}) the "
          "seen tool's action; *word*: nearest the action the word names; *hidden seen*: the hidden state (mean over "
          "T = 0, 5, 11) is nearest the seen object's compatible command.", ""]
    for name, pe in P.items():
        L += [f"**{name}**", "", "| test | figure | trained | untrained | stage I only | shuffled labels |", "|---|---|---|---|---|---|"]
        for label, prefix in trial_labels(n):
            for fig, suffix in (("seen", "follows_seen"), ("word", "follows_word"), ("hidden seen", "hidden_seen")):
                cells = [fmt_ci(pe["intervals"][c][f"{prefix}_{suffix}"]) for c in NULL_NAMES_ALL]
                L.append(f"| {label} | {fig} | " + " | ".join(cells) + " |")
        L.append("")
    L += ["## Stage II against stage III, paired over seeds", "",
          "| preset | figure | after II | after III | Wilcoxon W | p |", "|---|---|---|---|---|---|"]
    for name, pe in P.items():
        for label, k2, k3, unit in ((f"accuracy (II: {n.stage_II} commands, III: {n.stage_III})", "accuracy_after_II", "accuracy_after_III", "share"),
                                     ("accuracy, stage II commands", "accuracy_after_II", "accuracy_after_III_basic", "share"),
                                     ("DTW to own target, rad (mean over commands; lower is better)", "own_target_dtw_after_II",
                                      "own_target_dtw_after_III", "number")):
            t = pe["II_vs_III"][k3 if k3 != "own_target_dtw_after_III" else "dtw"]
            L.append(f"| {name} | {label} | {fmt_ci(pe['intervals']['trained'][k2], unit)} | "
                     f"{fmt_ci(pe['intervals']['trained'][k3], unit)} | {t['statistic']:.0f} | {fmt_p(t['p'])} |")
    L += ["", "## The paper's Fig. 4 pattern, seed by seed", "",
          f"| preset | iterative on the diagonal (of {n.iterative}) | non-iterative (of {n.non_iterative}) | PAINT nearest CUT | "
          "seeds with the paper's Fig. 4 pattern (the paper: 5/6, 6/6) | with the paper's Fig. 7 pattern (the paper: 12/12) | "
          "most frequent errors after II (seeds of all) |", "|---|---|---|---|---|---|---|"]
    for name, pe in P.items():
        iv, ps = pe["intervals"]["trained"], pe["per_seed"]["trained"]
        n = len(ps["accuracy_after_II"])
        errs = ", ".join(f"{c['command']} -> {c['nearest']} {c['seeds']}/{n}" for c in pe["confusions"]["after_II"][:4]) or "none"
        L.append(f"| {name} | {fmt_ci(iv['fig4_diagonal_iterative'], 'count')} | {fmt_ci(iv['fig4_diagonal_non_iterative'], 'count')} | "
                 f"{int(sum(ps.get('fig4_PAINT_nearest_CUT', [0])))}/{n} | {int(sum(ps['fig4_paper_pattern']))}/{n} | "
                 f"{int(sum(ps['fig7_paper_pattern']))}/{n} | {errs} |")
    return L + [""]


NULL_NAMES_ALL = ("trained", "untrained", "stage_I_only", "shuffled_labels")


def preset_evidence(evd, preset):
    """evidence.json's entry for a preset; the default's is the run with its own stage I."""
    return evd["presets"][f"default_{evd['default_stage_one']}" if preset == "default" else preset]


def stage_one_section(evd, n):
    P = evd["presets"]
    a, b = P["default_paired"], P["default_split"]
    L = ["## Stage I, both versions (default preset's other settings; trained networks)", "",
         "*paired*: the file's stage I (each action with its own tool's features); *split*: Sect. 5.1 (actions with the "
         f"vision silent, objects with the arm still, teacher-forced). The default preset uses `{evd['default_stage_one']}`; "
         "docs/network.md argues the choice from these figures.", "",
         "| figure | " + " | ".join(f"stage I {x['config']['stage_one']}" for x in (a, b)) + " |", "|---|---|---|"]
    keys = [("closed loop after II", "accuracy_after_II"), (f"closed loop after III ({n.stage_III})", "accuracy_after_III"),
            ("language only after II", "language_only_accuracy_after_II"),
            ("vision only after II", "vision_only_accuracy_after_II"),
            ("language only after III", "language_only_accuracy_after_III"),
            ("vision only after III", "vision_only_accuracy_after_III"),
            ("noun after II: follows seen object", "noun_after_II_follows_seen"),
            ("clean conflict after II: follows seen object", "conflict_after_II_follows_seen"),
            ("clean conflict after II: follows the words", "conflict_after_II_follows_word")]
    for label, k in keys:
        L.append(f"| {label} | {fmt_ci(a['intervals']['trained'][k])} | {fmt_ci(b['intervals']['trained'][k])} |")
    L.append(f"| stage I only: vision alone picks the action (vision only after II, stage I weights) | "
             f"{fmt_ci(a['intervals']['stage_I_only']['vision_only_accuracy_after_II'])} | "
             f"{fmt_ci(b['intervals']['stage_I_only']['vision_only_accuracy_after_II'])} |")
    return L + [""]


def sensitivity_section(evd, n):
    s = evd["sensitivity"]
    L = ["## The paper preset's sensitivity (learning rate x momentum; momentum BP, teacher forcing, split stage I)", "",
         f"{len(s['points'])} settings, {s['seeds']} seeds each. The paper's pattern (its Figs. 4 and 7, on its lexicon): "
         "after II the gray-map diagonal with PAINT nearest CUT (the paper's 5/6 iterative, 6/6 non-iterative), after III "
         "the paper's 12/12.", "",
         f"| lr | momentum | seeds converged I/II/III | after II | after III ({n.stage_III}) | abstract commands after III | "
         "PAINT nearest CUT (share of seeds) | seeds with the paper's Fig. 4 pattern | with the paper's Fig. 7 pattern | "
         "II vs III: W, p |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    points = s["points"] + ([s["classic_jordan"]] if s.get("classic_jordan") else [])
    for p in points:
        f = p["figures"]
        conv = "/".join(str(v) for v in p["seeds_converged"].values())
        t = p["paired_II_vs_III"]
        L.append(f"| {p['learning_rate']}{' (classic Jordan)' if p.get('classic_jordan') else ''} | {p['momentum']} | {conv} | {fmt_ci(f['accuracy_after_II'])} | "
                 f"{fmt_ci(f['accuracy_after_III'])} | {fmt_ci(f['accuracy_after_III_abstract'])} | "
                 f"{pct(f['fig4_PAINT_nearest_CUT']['mean']) if 'fig4_PAINT_nearest_CUT' in f else '-'} | "
                 f"{p['seeds_with_paper_pattern']['fig4_paper_pattern']} | {p['seeds_with_paper_pattern']['fig7_paper_pattern']} | "
                 f"{t['statistic']:.0f}, {fmt_p(t['p'])} |")
    if not s.get("classic_jordan"):
        L += ["", "Classic Jordan training (state units as plain inputs): not run, the batched trainer does not "
              "implement `classic_jordan` yet."]
    return L + [""]


def claims_figure(pe, title, path):
    """Every claim's per-seed figure: trained networks beside each null, one dot per seed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = pe["claims"]
    conds = [c for c in NULL_NAMES_ALL if c in pe["per_seed"]]
    cols = 5
    fig, axes = plt.subplots((len(rows) + cols - 1) // cols, cols, figsize=(3.2 * cols, 2.9 * ((len(rows) + cols - 1) // cols)))
    for ax, row in zip(axes.flat, rows):
        for i, c in enumerate(conds):
            y = pe["per_seed"][c][row["metric"]]
            x = i + (np.arange(len(y)) - len(y) / 2) * 0.6 / max(len(y), 1)
            ax.plot(x, y, "o", ms=3, color="k" if c == "trained" else "tab:gray")
            ax.plot([i - 0.35, i + 0.35], [np.mean(y)] * 2, color="tab:red", lw=2)
        ax.set_xticks(range(len(conds)), [c.replace("_", " ") for c in conds], rotation=30, ha="right", fontsize=7)
        ax.set_title(f"{row['key']}: {row['verdict']}", fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    for ax in list(axes.flat)[len(rows):]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path.name


def generalisation_section(folder):
    """results/report.md's section beyond the paper's lexicon, from scripts/generalise.sh's JSON in `folder`
    (lexicon_report.summary_section); nothing when generalise.sh has not written there."""
    if not folder.is_dir():
        return []
    from .lexicon_report import summary_section
    return summary_section(folder, f"{folder.name}/") + [""]


def conditions_line(evd):
    """What every figure below was made with, read from the run records (never typed)."""
    rec = evd.get("provenance") or {}
    stage_one = ", ".join(f"{name}: stage I `{pe['config']['stage_one']}`, preset `{pe['config']['preset']}`"
                          for name, pe in evd["presets"].items())
    commit = (rec.get("commit") or "unknown")[:12] + ("+changes" if str(rec.get("commit", "")).endswith("+changes") else "")
    perturb = evd.get("perturbations") or {}
    line = (f"Conditions: {provenance.label(rec)} (`{rec.get('data', evd['data'])}`, sha256 {rec.get('data_sha256', '?')}), "
            f"code {commit}; {stage_one}.")
    if perturb.get("kinds"):
        line += (f" Every preset's claims were judged again under the native build and with the joints jittered by "
                 f"N(0, {perturb['jitter_rad']:g} rad) (seed {perturb['jitter_seed']}); a verdict that changes is "
                 "marked **fragile**.")
    return line


def main(argv=None):
    import argparse
    p = argparse.ArgumentParser(prog="python -m grounding_lab.summary",
                                description="results/report.md and metrics.json from evidence.json and the presets' "
                                            "evaluations")
    p.add_argument("out", help="the results folder (evidence.json, PRESET/evaluation.json)")
    p.add_argument("presets", nargs="+", help="the presets' folders under OUT (default paper)")
    a = p.parse_args(sys.argv[1:] if argv is None else argv)
    out, presets = Path(a.out), a.presets
    needed = [out / "evidence.json"] + [out / q / f for q in presets for f in ("evaluation.json", "metrics.json")]
    missing = [str(f) for f in needed if not f.is_file()]
    if missing:
        print(f"summary: {missing[0]} does not exist (scripts/reproduce.sh writes it)", file=sys.stderr)
        return 2
    evd = json.loads((out / "evidence.json").read_text())
    combined, counts = {}, None
    for p in presets:
        ev = json.loads((out / p / "evaluation.json").read_text())
        tr = json.loads((out / p / "metrics.json").read_text())
        counts = counts or Counts.of_evaluation(ev)      # every preset is trained on evd["data"]
        combined[p] = headline(ev, tr)
        combined[p]["claims"] = {r["key"]: {"verdict": r["verdict"], "trained": r["trained"],
                                            "p": {n: t["p"] for n, t in r["tests"].items()},
                                            "fragile": r.get("fragile"),
                                            "perturbed": {k: v["verdict"] for k, v in (r.get("perturbed") or {}).items()}}
                                 for r in preset_evidence(evd, p)["claims"]}
        combined[p]["provenance"] = preset_evidence(evd, p).get("provenance")
    (out / "metrics.json").write_text(json.dumps(combined, indent=2))
    L = ["# Results: Jordan P-RNN grounding USE / MAKE", "",
         "Produced by `scripts/reproduce.sh`" + (" **--quick** (3 seeds, 300 epochs: a CI check, not a result)" if evd["quick"] else "")
         + " (minutes per part, each its own process: "
         + ", ".join(f"{k} {v / 60:.1f}" for k, v in evd["seconds"].items()) + "). Per-preset reports with every figure: "
         + ", ".join(f"[{p}]({p}/report.md)" for p in presets) + ". Numbers: `metrics.json`, per seed: `evidence.json`.", "",
         conditions_line(evd), "",
         "## Claims", "", evd["verdict_rule"], "",
         "Nulls: *untrained* = each seed's initial weights; *stage I only* = each seed after stage I; *shuffled labels* = "
         "stages II and III trained from the same stage I with every sequence hearing another sequence's words "
         f"(five derangements, seeds {evd['shuffle_seed']} + k; seed k of the networks takes number k mod 5). All figures closed loop, per seed, then mean over seeds with a 95% "
         "t-interval. Shares of trials unless a number is shown.", ""]
    for p in presets:
        L += claims_section(p, preset_evidence(evd, p))
        fig = claims_figure(preset_evidence(evd, p), f"{p} preset: per-seed figures of every claim, trained and nulls "
                            "(red: mean)", out / f"claims_{p}.png")
        L += [f"![claims, {p}]({fig})", ""]
    L += [f"Shipped seed (the per-preset reports' single-seed figures, `best.pt`): {evd['shipped_seed_criterion']}.", ""]
    L += evidence_sections(evd, counts) + stage_one_section(evd, counts) + sensitivity_section(evd, counts)
    L += ["## Accuracy and convergence (trained networks)", "",
          "| preset | seeds | closed loop after II | after III | open loop after II | after III | targets met (>= 92% / 95%) | train s |",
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
    L += ["", "Word outputs (closed loop, arg-max correct over all steps):", "", "| preset | after | action word | object word |",
          "|---|---|---|---|"]
    for p, h in combined.items():
        for k, w in h["word_accuracy"].items():
            L.append(f"| {p} | {k[6:]} | {pct(w['action_word'])} | {pct(w['object_word'])} |")
    L += ["", "Choices behind each preset and the discussion: `docs/network.md`.", ""]
    L += generalisation_section(out / "generalisation")
    (out / "report.md").write_text("\n".join(L))
    return 0


if __name__ == "__main__":
    sys.exit(main())
