"""results/generalisation/report.md from the JSON files of scripts/generalise.sh.

    python -m grounding_lab.lexicon_report results/generalisation

Reads DIR/paper/generalisation.json, DIR/many_to_many/generalisation.json,
DIR/stage4/stage4*.json (one per model) and DIR/growth/growth.json (any that exist) and writes DIR/report.md.
Every number is read from those files; a missing file is reported as not run.
"""
import json
import sys
from pathlib import Path

import numpy as np

from . import models

GOAL = 0.90      # the goal for held-out abstract commands, many-to-many lexicon


def pct(x):
    return f"{100 * x:.1f}%"


def ci(iv, share=True):
    """mean [95% interval]; a share's interval is cut to [0, 1] (a difference's is not)."""
    lo, hi = iv["ci95"]
    if share:
        lo, hi = max(lo, 0.0), min(hi, 1.0)
    return f"{pct(iv['mean'])} [{pct(lo)}, {pct(hi)}]"


def p(test):
    return f"p = {test['p']:.2g} ({test['nonzero']}/{test['n']} seeds differ, mean diff {100 * test['mean_difference']:+.1f} pts)"


def load(path):
    return json.loads(path.read_text()) if path.is_file() else None


def load_generalisation(folder):
    """generalisation.json, with the splits of generalisation_<splits>.json (splits run in
    their own processes with --reuse) merged in."""
    parts = [json.loads(f.read_text()) for f in sorted(folder.glob("generalisation*.json"))]
    if not parts:
        return None
    from .generalisation import combine
    merged = dict(parts[0], splits={})
    for part in parts:
        merged["fold_max_epochs"] = part["fold_max_epochs"]
        for split, r in part["splits"].items():
            have = merged["splits"].get(split)
            if have is None or not r.get("applicable"):
                merged["splits"][split] = r
                continue
            # the same split's folds from several processes: combine their trials
            trials = {k: have["fold_trials"][k] + r["fold_trials"][k] for k in r["fold_trials"]}
            both = combine(trials, have["folds"] + r["folds"])
            both.update(applicable=True, folds_n=have["folds_n"] + r["folds_n"],
                        networks=have["networks"] + r["networks"], seconds=have["seconds"] + r["seconds"],
                        converged_stage_III=have["converged_stage_III"] + r["converged_stage_III"],
                        seed_epochs=have["seed_epochs"] + r["seed_epochs"])
            merged["splits"][split] = both
    return merged


def generalisation_section(name, g):
    if g is None:
        return [f"### {name}", "", "Not run.", ""]
    cfg = g["config"]
    L = [f"### {name}", "",
         f"Data `{g['data']}`; {cfg['seeds']} seeds, preset `{cfg.get('preset', '?')}` with stage I "
         f"`{cfg.get('stage_one', '?')}` (from the run's config); held-out folds trained up to "
         f"{g['fold_max_epochs']} epochs per stage (full run: {cfg['max_epochs']}).", "",
         "Whole run, every command trained (closed loop, after III):", "",
         "| figure | mean [95% t-interval] |", "|---|---|"]
    fr = g["full_run"]["intervals"]
    for k in ("accuracy_after_II", "accuracy_after_III", "accuracy_after_III_abstract", "vision_only_after_III",
              "language_only_after_III", "both_silent_after_III"):
        L.append(f"| {k.replace('_', ' ')} | {ci(fr[k])} |")
    t = g["full_run"]["tests"]
    L += ["", f"Full vs vision only: {p(t['full_vs_vision_only'])}; full vs language only: "
          f"{p(t['full_vs_language_only'])}.", "",
          "Held-out commands (accuracy on the commands a fold never heard; nulls and ablations on the same trials):", "",
          "| split | folds x seeds | held out | stage-II-only null | vision only | language only | "
          "in-sample reference | trained commands | held out vs null | held out vs vision only |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for split, r in g["splits"].items():
        if not r.get("applicable"):
            L.append(f"| {split} | not applicable: {r['reason']} | | | | | | | | |")
            continue
        i, tt = r["intervals"], r["tests"]
        L.append(f"| {split} | {r['folds_n']} x {cfg['seeds']} | **{ci(i['held_out'])}** | "
                 f"{ci(i['stage_II_only_null'])} | {ci(i['held_out_vision_only'])} | "
                 f"{ci(i['held_out_language_only'])} | {ci(i['in_sample_reference'])} | {ci(i['trained_commands'])} | "
                 f"{p(tt['held_out_vs_stage_II_only_null'])} | {p(tt['held_out_vs_vision_only'])} |")
    L.append("")
    for split, r in g["splits"].items():
        if r.get("applicable"):
            v = r["verdict"]
            below = r["tests"]["held_out_vs_stage_II_only_null"]
            if below["p"] < 0.05 and below["mean_difference"] < 0:
                L.append(f"- {split}: the held-out commands are **significantly worse than the null** (the same networks "
                         f"before any abstract word): {p(below)}. Learning the abstract word on the other tools pulls "
                         "the never-heard command towards their actions instead of composing it with the tool seen.")
            L.append(f"- {split}: generalisation beyond the null **{'shown' if v['generalises_beyond_null'] else 'not shown'}**; "
                     f"language needed (beats vision only) **{'shown' if v['language_needed'] else 'not shown'}**. "
                     "Per fold: " + ", ".join(f"{f['held_out']} {pct(f['accuracy'])}" for f in r["folds"]) + ".")
    L.append("")
    return L


def stage4_results(d):
    """Every stage IV result in DIR/stage4 (stage4.json: the reference model; stage4_<label>.json:
    the others), by label, the reference first."""
    out = {}
    for f in sorted((d / "stage4").glob("stage4*.json")):
        r = load(f)
        out[r.get("label", models.REFERENCE)] = r      # a result made before the interface: the reference's
    return dict(sorted(out.items(), key=lambda kv: (kv[0] != models.REFERENCE, kv[0])))


def stage4_section(results):
    L = ["### Words learned later (stage IV)", ""]
    if not results:
        return L + ["Not run.", ""]
    first = next(iter(results.values()))
    L += [f"New actions {', '.join(first['new_actions'])}; new words {', '.join(first['new_words'])} (paper lexicon). "
          "Every model: `python -m grounding_lab.stage4 --model NAME` (the model interface's train_stage4).", ""]
    for lab, s in results.items():
        i, t = s["intervals"], s["tests"]
        L += [f"#### {lab}" + (f" ({s['n_params']} parameters)" if "n_params" in s else ""), "",
              f"{s['config']['seeds']} seeds, each stage capped at {s['config']['max_epochs']} epochs. Stage IV sets: "
              f"{s['stage_IV_sets']} sequences; converged {s['stage_IV_converged']}, median epochs "
              f"{s['stage_IV_epochs_median']}. From scratch: {s['from_scratch_source']}.", "",
              "| condition | new commands | old commands | forgetting (old: base - after) |", "|---|---|---|---|",
              f"| base (old words only, before IV) | {ci(i['base_new'])} | {ci(i['base_old'])} | |",
              f"| stage IV without rehearsal | {ci(i['without_rehearsal_new'])} | {ci(i['without_rehearsal_old'])} | "
              f"{ci(i['without_rehearsal_forgetting'], share=False)} |",
              f"| stage IV with rehearsal | {ci(i['with_rehearsal_new'])} | {ci(i['with_rehearsal_old'])} | "
              f"{ci(i['with_rehearsal_forgetting'], share=False)} |",
              f"| from scratch (all words, stages I-III) | {ci(i['from_scratch_new'])} | {ci(i['from_scratch_old'])} | |",
              "", "Paired Wilcoxon tests over seeds:", ""]
        L += [f"- {k.replace('_', ' ')}: {p(v)}" for k, v in t.items()] + [""]
    return L


def growth_section(g):
    if g is None:
        return ["### Cost against lexicon size", "", "Not run.", ""]
    L = ["### Cost against lexicon size", "",
         f"Synthetic lexicons (grounding_lab.growth), {g['seeds']} seeds, at most {g['max_epochs_per_stage']} epochs "
         "per stage (a fixed budget, so accuracy is at equal training, not at convergence). Plot: `growth/growth.png`.", "",
         "| tools | inputs | outputs | stage III sequences | dataset s | training s | ms per seed-epoch | "
         "evaluation s | accuracy after III | chance |", "|---|---|---|---|---|---|---|---|---|---|"]
    for q in g["points"]:
        L.append(f"| {q['tools']} | {q['inputs']} | {q['outputs']} | {q['sequences_stage_III']} | "
                 f"{q['dataset_seconds']:.2f} | {q['train_seconds']:.0f} | "
                 f"{1e3 * q['train_seconds'] / max(q['seed_epochs'], 1):.2f} | {q['eval_seconds']:.1f} | "
                 f"{ci(q['accuracy_after_III'])} | {pct(q['chance'])} |")
    L += ["", f"Complexity: {g['complexity']}", "",
          "Times are wall seconds on a 2-core machine with other work beside the runs: compare within the table "
          "only.", ""]
    return L


def write(dirpath):
    d = Path(dirpath)
    paper, m2m = load_generalisation(d / "paper"), load_generalisation(d / "many_to_many")
    L = ["# Beyond the paper's lexicon", ""] + models_section(d) + [
         "## The reference model's held-out commands", "",
         "Made by `scripts/generalise.sh` (grounding_lab.generalisation, stage4, growth, lexicon_report). "
         "Accuracy is closed-loop nearest-target accuracy (the produced movement's DTW is smallest to its own "
         "action's recorded trajectory, among its class and among all targets), per seed, mean with a 95% "
         "t-interval over seeds; tests are Wilcoxon signed-rank, paired over seeds (grounding_lab.stats).", "",
         "## Held-out commands", ""]
    L += generalisation_section("Paper lexicon (data/lexicon.json: one tool per action)", paper)
    L += ["## A lexicon where language must steer", "", lexicon_description(m2m), ""]
    L += generalisation_section("Many-to-many lexicon", m2m)
    if m2m is not None:
        L += [goal_line(m2m), ""]
    L += ["## Words learned later", ""]
    L += stage4_section(stage4_results(d))
    L += ["## Cost growth", ""]
    L += growth_section(load(d / "growth" / "growth.json"))
    (d / "report.md").write_text("\n".join(L) + "\n")
    (d / "headline.md").write_text("\n".join(headline(paper, m2m, load(d / "stage4" / "stage4.json"),
                                                     load(d / "growth" / "growth.json"))) + "\n")
    return d / "report.md"


def goal_line(m2m):
    """Issue 10's goal on the many-to-many lexicon, met or not, from the held-out means."""
    reached = [s for s, r in m2m["splits"].items() if r.get("applicable") and r["intervals"]["held_out"]["mean"] >= GOAL]
    return (f"Goal (>= {pct(GOAL)} on held-out abstract commands, many-to-many lexicon): "
            + (f"reached on {', '.join(reached)}." if reached else "**not reached** on any split; the figures "
               "are what was measured."))


def lexicon_description(g):
    """What the lexicon of a generalisation run affords, read from its dataset's lexicon."""
    if g is None:
        return "Not run."
    path = Path(g["data"])
    if not path.is_file():
        return f"Data `{g['data']}` (not found here, so its tools are not listed)."
    actions = json.loads(path.read_text())["lexicon"]["actions"]
    tools = list(dict.fromkeys(a["tool"] for a in actions))
    affords = {t: [a for a in actions if a["tool"] == t] for t in tools}
    one_each = all(sorted(a["iterative"] for a in affords[t]) == [False, True] for t in tools)
    return (f"Data `{g['data']}`: {len(tools)} tools for {len(actions)} actions"
            + (", each tool affording one iterative and one non-iterative action" if one_each else "")
            + " (" + "; ".join(f"{t}: {', '.join(a['name'] for a in affords[t])}" for t in tools) + "). "
            "Where a tool affords several actions, seeing it leaves them open; the words choose.")


def summary_section(dirpath, link="generalisation/"):
    """results/report.md's section beyond the paper's lexicon: the budgets the JSON records, then headline();
    `link` is DIR as seen from results/report.md."""
    d = Path(dirpath)
    paper, m2m = load_generalisation(d / "paper"), load_generalisation(d / "many_to_many")
    budgets = "".join(f" {name}: {g['config']['seeds']} seeds, held-out folds trained up to {g['fold_max_epochs']} "
                      f"epochs per stage, the full run up to {g['config']['max_epochs']}."
                      for name, g in (("Paper lexicon", paper), ("Many-to-many lexicon", m2m)) if g)
    L = ["## Beyond the paper's lexicon", "",
         "Held-out commands, a many-to-many lexicon where the words must choose the action, words learned later and "
         f"the cost of a larger lexicon: [`{link}report.md`]({link}report.md) (made by `scripts/generalise.sh`; "
         "closed-loop nearest-target accuracy, mean [95% t-interval] over seeds, Wilcoxon paired over seeds)." + budgets, ""]
    return L + headline(paper, m2m, load(d / "stage4" / "stage4.json"), load(d / "growth" / "growth.json"), link)


def headline(paper, m2m, s4, growth, link="generalisation/"):
    """A few lines for results/report.md's section beyond the paper's lexicon (the rest: generalisation/report.md)."""
    L = []
    for name, g in (("paper lexicon", paper), ("many-to-many lexicon", m2m)):
        if g is None:
            continue
        fr = g["full_run"]["intervals"]
        L.append(f"- {name}, all commands trained: closed loop after III {ci(fr['accuracy_after_III'])}, vision only "
                 f"{ci(fr['vision_only_after_III'])}, language only {ci(fr['language_only_after_III'])}.")
        for split, r in g["splits"].items():
            if r.get("applicable"):
                i = r["intervals"]
                L.append(f"  - held out, {split}: {ci(i['held_out'])} (null, no abstract word learned: "
                         f"{ci(i['stage_II_only_null'])}; vision only {ci(i['held_out_vision_only'])}); "
                         f"verdict: {'generalises' if r['verdict']['generalises_beyond_null'] else 'not shown'}, "
                         f"language {'needed' if r['verdict']['language_needed'] else 'not shown to be needed'}.")
            else:
                L.append(f"  - held out, {split}: not applicable ({r['reason']}).")
    if m2m:
        L.append(f"- {goal_line(m2m)}")
    if s4:
        i = s4["intervals"]
        L.append(f"- stage IV ({', '.join(s4['new_actions'])} learned later): new commands without rehearsal "
                 f"{ci(i['without_rehearsal_new'])}, with {ci(i['with_rehearsal_new'])}, from scratch "
                 f"{ci(i['from_scratch_new'])}; old commands {ci(i['base_old'])} before, "
                 f"{ci(i['without_rehearsal_old'])} / {ci(i['with_rehearsal_old'])} after (without / with rehearsal).")
    if growth:
        pts = growth["points"]
        L.append("- cost growth (synthetic, " + ", ".join(
            f"{q['tools']} tools: {1e3 * q['train_seconds'] / max(q['seed_epochs'], 1):.2f} ms per seed-epoch, "
            f"accuracy {ci(q['accuracy_after_III'])}" for q in pts) + f"); plot `{link}growth/growth.png`. "
            f"Complexity: {growth['complexity']}")
    return L



# --- every model family on held-out commands (grounding_lab.compose) --------------------

GOALS = (("paper", "loo", "paper lexicon, leave-one-out", "held out >= 95%, never below its null"),
         ("many_to_many", "loo", "many-to-many, leave-one-out, 6 tools",
          "held out >= 90%, trained >= 95%, from a learned model"),
         ("many_to_many_48", "tool_pairs", "many-to-many, 48 tools, two-tool split", "held out >= 90%"))


def model_results(d):
    """{lexicon folder: {label: result}} from DIR/models/<lexicon>/<label>.json."""
    out = {}
    for f in sorted((Path(d) / "models").glob("*/*.json")):
        out.setdefault(f.parent.name, {})[f.stem] = json.loads(f.read_text())
    return out


def tools_per_word(r):
    """Tools per abstract word, read from the held-out commands the run's splits name (every abstract
    command is held out once across a split's folds)."""
    for sp in r["splits"].values():
        if sp.get("applicable"):
            tools = {}
            for f in sp["folds"]:
                for cmd in f["held_out"].split(" + "):
                    word, tool = cmd.split(" ", 1)
                    tools.setdefault(word, set()).add(tool)
            return max(len(t) for t in tools.values())
    return r["tools_per_abstract_word"]


SPLIT_TITLES = {"loo": "leave-one-out", "tool_pairs": "two tools' abstract commands held out"}


def models_figure(res, path):
    """Held-out command accuracy against tools per abstract word, one panel per split (leave-one-out,
    two-tool), one line per model with 95% intervals, chance and each model's stage-II-only null
    (dashed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    labels = sorted({lab for lex, by in res.items() if lex != "paper" for lab in by})
    colour = {lab: f"C{i}" for i, lab in enumerate(labels)}
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.8), sharey=True)
    for ax, split in zip(axes, SPLIT_TITLES):
        split_panel(ax, res, split, colour)
    axes[0].set_ylabel("held-out command accuracy (%)")
    handles = {}             # one legend for both panels: a model may be in one of them only
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    axes[1].legend(handles.values(), handles.keys(), fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def split_panel(ax, res, split, colour):
    lines = {}
    for lex, by in res.items():
        if lex == "paper":
            continue        # one tool per action: not a lexicon where the words must choose
        for lab, r in by.items():
            sp = r["splits"].get(split)
            if sp and sp.get("applicable"):
                lines.setdefault(lab, []).append((tools_per_word(r), sp["intervals"]["held_out"]["command"],
                                                  sp["intervals"]["stage_II_only"]["command"], r["chance"]))
    chance_pts = {}
    for i, (lab, pts) in enumerate(sorted(lines.items())):
        pts.sort(key=lambda q: q[0])
        x = np.array([q[0] for q in pts], float) * (1 + 0.04 * (i - (len(lines) - 1) / 2))
        m = np.array([q[1]["mean"] for q in pts])
        lo = m - np.clip([q[1]["ci95"][0] for q in pts], 0, 1)
        hi = np.clip([q[1]["ci95"][1] for q in pts], 0, 1) - m
        ax.errorbar(x, 100 * m, yerr=100 * np.vstack([lo, hi]), marker="o", capsize=4, color=colour[lab],
                    label=f"{lab} held out")
        ax.plot(x, [100 * q[2]["mean"] for q in pts], ls="--", marker="x", ms=9, color=colour[lab],
                alpha=0.7, label=f"{lab} null (before abstract words)")
        for q in pts:
            chance_pts[q[0]] = q[3]
    if len(set(chance_pts.values())) == 1:
        ax.axhline(100 * next(iter(chance_pts.values())), color="k", ls=":", label="chance (1 / actions)")
    elif chance_pts:
        xs = sorted(chance_pts)
        ax.plot(xs, [100 * chance_pts[x] for x in xs], color="k", ls=":", label="chance (1 / actions)")
    ax.axhline(90, color="grey", lw=0.8, ls="-.", label="goal 90%")
    missing = [n for n in (6, 12, 24, 48) if n not in chance_pts]
    if missing:
        ax.text(0.98, 0.02, "not run: " + ", ".join(map(str, missing)) + " tools", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=8, color="grey")
    ax.set_xscale("log", base=2)
    ax.set_xticks([6, 12, 24, 48])
    ax.set_xticklabels(["6", "12", "24", "48"])
    ax.set_xlim(4.5, 60)
    ax.set_ylim(0, 100)
    ax.set_title(SPLIT_TITLES[split], fontsize=10)
    ax.set_xlabel("tools per abstract word (many-to-many lexicons)")


def _mean(r, split, cond, measure="command"):
    return r["splits"][split]["intervals"][cond][measure]["mean"]


def goals_table(res):
    L = ["| lexicon | goal | best model (held out) | measured | status |", "|---|---|---|---|---|"]
    for lex, split, what, goal in GOALS:
        by = {k: r for k, r in res.get(lex, {}).items() if r["splits"].get(split, {}).get("applicable")}
        if not by:
            L.append(f"| {what} | {goal} | - | not run | **not shown** (not run) |")
            continue
        lab, r = max(by.items(), key=lambda kv: _mean(kv[1], split, "held_out"))
        sp = r["splits"][split]
        i = sp["intervals"]
        held = i["held_out"]["command"]["mean"]
        trained = i["trained_commands"]["command"]["mean"]
        null = i["stage_II_only"]["command"]["mean"]
        if lex == "paper":
            ok = held >= 0.95 and held - null >= 0
            measured = (f"held out {ci(i['held_out']['command'])}, null {ci(i['stage_II_only']['command'])} "
                        f"(held out - null {100 * (held - null):+.1f} pts)")
        elif lex == "many_to_many":
            ok = held >= 0.90 and trained >= 0.95 and sp["verdict"]["command"]
            measured = (f"held out {ci(i['held_out']['command'])}, trained {ci(i['trained_commands']['command'])}, "
                        f"beats every null: {'yes' if sp['verdict']['command'] else 'no'}")
        else:
            ok = held >= 0.90
            measured = (f"held out {ci(i['held_out']['command'])} ({r['config']['seeds']} seeds); pair "
                        f"{ci(i['held_out']['pair'])}, class {ci(i['held_out']['class'])}; {basic_name(r)} "
                        f"after stage II {ci(r['full_run']['intervals']['after_II_basic'])}, stage II "
                        f"converged {r['full_run']['stages'][1]['converged']}/{r['full_run']['stages'][1]['networks']} "
                        f"within the cap of {r['max_epochs']}")
        L.append(f"| {what} | {goal} | {lab} | {measured} | **{'met' if ok else 'not shown'}** |")
    return L


def carried_to_basic(r):
    """Whether r's family carries a held-out command to a basic one (its module says)."""
    return models.trait(r["model"], "CARRIED_TO_BASIC")


def basic_name(r):
    return "its generator's basic commands" if carried_to_basic(r) else "its basic commands"


def split_table(by, split):
    L = ["| model | parameters | held out: command | class | pair | null: before abstract words | untrained | "
         "shuffled labels | vision only | language only | trained commands | beats every null (command / class / pair) | "
         "stage III converged |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for lab, r in sorted(by.items()):
        sp = r["splits"].get(split)
        if not sp or not sp.get("applicable"):
            continue
        i, v, c = sp["intervals"], sp["verdict"], sp["stage_III"]
        L.append(f"| {lab} | {r['n_params']} | **{ci(i['held_out']['command'])}** | {ci(i['held_out']['class'])} | "
                 f"{ci(i['held_out']['pair'])} | {ci(i['stage_II_only']['command'])} | {ci(i['untrained']['command'])} | "
                 f"{ci(i['shuffled_labels']['command'])} | {ci(i['vision_only']['command'])} | "
                 f"{ci(i['language_only']['command'])} | {ci(i['trained_commands']['command'])} | "
                 f"{'yes' if v['command'] else 'no'} / {'yes' if v['class'] else 'no'} / {'yes' if v['pair'] else 'no'} | "
                 f"{c['converged']}/{c['networks']} (cap {c['cap']}, median {c['epochs_median']:.0f}) |")
    return L


def paired_models(by, split, ref=None, skip=()):
    """Each model (but those in `skip`) against the reference `ref`, held-out command accuracy, seed k
    against seed k."""
    from .stats import paired_test
    ref = ref or models.REFERENCE
    if ref not in by or not by[ref]["splits"].get(split, {}).get("applicable"):
        return []
    base = by[ref]["splits"][split]["per_seed"]["held_out"]
    L = []
    for lab, r in sorted(by.items()):
        sp = r["splits"].get(split)
        if lab == ref or lab in skip or not sp or not sp.get("applicable"):
            continue
        if r["config"]["first_seed"] != by[ref]["config"]["first_seed"]:
            continue
        n = min(len(sp["per_seed"]["held_out"]["command"]), len(base["command"]))      # seeds 0..n-1 of both
        for m in ("command", "class", "pair"):
            t = paired_test(sp["per_seed"]["held_out"][m][:n], base[m][:n])
            L.append(f"- {lab} vs {ref} (seeds {r['config']['first_seed']}..{r['config']['first_seed'] + n - 1}), "
                     f"held-out {m} accuracy: {p(t)}")
    return L


def reading(res):
    """What the figures say, per lexicon and split, read from them (nothing typed in)."""
    L = []
    for lex, by in sorted(res.items()):
        for split in ("loo", "tool_pairs"):
            for lab, r in sorted(by.items()):
                sp = r["splits"].get(split)
                if not sp or not sp.get("applicable"):
                    continue
                i, t = sp["intervals"], sp["tests"]
                held, null = i["held_out"]["command"]["mean"], i["stage_II_only"]["command"]["mean"]
                below = t["held_out_vs_stage_II_only"]["command"]
                gen = r["full_run"]["intervals"]["after_II_basic"]["mean"]
                if below["p"] < 0.05 and below["mean_difference"] < 0:
                    L.append(f"- {lex}, {split}, {lab}: held out {pct(held)} is **below its null** before any abstract "
                             f"word ({pct(null)}; {p(below)}): learning the word on the other tools hurts the "
                             "never-heard command (negative transfer).")
                elif sp["verdict"]["command"]:
                    pair = i["held_out"]["pair"]["mean"]
                    bound = f"{basic_name(r)} after stage II: {pct(gen)}" + (
                        " (a held-out command can only be as right as the movement the generator makes for the "
                        "basic command it is carried to)" if carried_to_basic(r) else "")
                    L.append(f"- {lex}, {split}, {lab}: held out {pct(held)} beats every null. Pair accuracy "
                             f"{pct(pair)} (the right one of the tool's actions), command accuracy {pct(held)}; "
                             f"{bound}.")
                else:
                    few = (f" With {below['n']} seeds the smallest two-sided Wilcoxon p is {2 / 2 ** below['n']:.3g}, "
                           "so no difference can be shown." if below["n"] <= 5 else "")
                    L.append(f"- {lex}, {split}, {lab}: held out {pct(held)}, null {pct(null)}: not shown to differ "
                             f"({p(below)}).{few}")
    return L


def cost_table(res):
    L = ["| lexicon | model | seeds | full run s (cap per stage) | held-out splits s (fold cap) | load at the end |",
         "|---|---|---|---|---|---|"]
    total = 0.0
    for lex, by in sorted(res.items()):
        for lab, r in sorted(by.items()):
            splits = sum(sp.get("seconds", 0) for sp in r["splits"].values())
            total += r["seconds"]
            load = r.get("machine", {}).get("load_1min_at_end")
            L.append(f"| {lex} | {lab} | {r['config']['seeds']} | {r['full_run_seconds']:.0f} ({r['max_epochs']}) | "
                     f"{splits:.0f} ({r['fold_max_epochs']}) | {'-' if load is None else load} |")
    return L + ["", f"Summed over these runs: {total / 60:.0f} minutes of wall time. Runs made at once share the "
                "machine's cores, so a time compares only with others at a like load (the 1-minute load average "
                "at a run's end, where it was recorded)."]


def models_section(d):
    res = model_results(d)
    if not res:
        return ["## Every model on held-out commands", "", "Not run.", ""]
    models_figure(res, Path(d) / "models.png")
    L = ["## Every model on held-out commands", "",
         "![held-out accuracy against tools per abstract word](models.png)", "",
         "Held-out command accuracy against the number of tools each abstract word is heard with (left: "
         "leave-one-out; right: two tools' abstract commands held out), one line per model (mean, 95% "
         "t-interval over seeds), each model's null before any abstract word (dashed) and chance. Made by "
         "`python -m grounding_lab.compose` (docs/models.md); every model goes through the same evaluation. "
         "Points of lexicons not run are absent.", "",
         "### Goals", ""] + goals_table(res) + ["", "### What the figures say", ""] + reading(res) + [""]
    for lex, by in sorted(res.items()):
        any_r = next(iter(by.values()))
        L += [f"### {lex} (`{any_r['data']}`, {tools_per_word(any_r)} tools per abstract word, "
              f"chance {pct(any_r['chance'])})", ""]
        if lex == "paper":
            L += ["Each tool here affords one action, so pair accuracy is 100% for any movement and the tool alone "
                  "names the action: a held-out figure equal to its null is what a model that only reads the tool "
                  "gets, and composition cannot be shown on this lexicon.", ""]
        L += ["Full runs (every command trained; closed-loop command accuracy):", "",
              "| model | parameters | seeds | after II (basic) | after III (all) | after III (abstract) | "
              "converged per stage (cap) | full run s |", "|---|---|---|---|---|---|---|---|"]
        for lab, r in sorted(by.items()):
            fr = r["full_run"]
            conv = ", ".join(f"{s['converged']}/{s['networks']}" for s in fr["stages"])
            L.append(f"| {lab} | {r['n_params']} | {r['config']['seeds']} | {ci(fr['intervals']['after_II_basic'])} | "
                     f"{ci(fr['intervals']['after_III_all'])} | {ci(fr['intervals']['after_III_abstract'])} | "
                     f"{conv} ({r['max_epochs']}) | {r['full_run_seconds']:.0f} |")
        L.append("")
        for split in ("loo", "tool_pairs"):
            rows = split_table(by, split)
            if len(rows) > 2:
                L += [f"Held out, {split} (nulls and ablations on the same trials):", ""] + rows + [""]
                L += paired_models(by, split)
                reference = [lab for lab in by if by[lab]["model"] == models.REFERENCE]
                for ref in sorted(lab for lab in reference if lab != models.REFERENCE):      # the size controls
                    L += paired_models(by, split, ref, skip=reference)
                L += [""]
                for lab, r in sorted(by.items()):
                    sp = r["splits"].get(split)
                    if sp and sp.get("applicable"):
                        L.append(f"- {lab}, per fold (command accuracy): " + ", ".join(
                            f"{f['held_out']} {pct(f['command'])}" for f in sp["folds"]) + ".")
                L.append("")
    L += ["### Cost", ""] + cost_table(res) + [""]
    return L


if __name__ == "__main__":
    folder = sys.argv[1] if len(sys.argv) > 1 else "results/generalisation"
    if len(sys.argv) > 2 or not Path(folder).is_dir():
        print(f"lexicon_report: no folder {folder!r} of generalisation results (usage: python -m "
              "grounding_lab.lexicon_report [DIR], a folder scripts/generalise.sh wrote)", file=sys.stderr)
        sys.exit(2)
    print(write(folder))
