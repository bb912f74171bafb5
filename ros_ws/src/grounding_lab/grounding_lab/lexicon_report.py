"""results/generalisation/report.md from the JSON files of scripts/generalise.sh.

    python -m grounding_lab.lexicon_report results/generalisation

Reads DIR/paper/generalisation.json, DIR/many_to_many/generalisation.json,
DIR/stage4/stage4.json and DIR/growth/growth.json (any that exist) and writes DIR/report.md.
Every number is read from those files; a missing file is reported as not run.
"""
import json
import sys
from pathlib import Path

GOAL = 0.90      # issue 10: held-out abstract commands, many-to-many lexicon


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
         f"Data `{g['data']}`; {cfg['seeds']} seeds, default preset; held-out folds trained up to "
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


def stage4_section(s):
    if s is None:
        return ["### Words learned later (stage IV)", "", "Not run.", ""]
    i, t = s["intervals"], s["tests"]
    L = ["### Words learned later (stage IV)", "",
         f"New actions {', '.join(s['new_actions'])}; new words {', '.join(s['new_words'])}; "
         f"{s['config']['seeds']} seeds. Stage IV sets: {s['stage_IV_sets']} sequences; converged "
         f"{s['stage_IV_converged']}, median epochs {s['stage_IV_epochs_median']}. From scratch: "
         f"{s['from_scratch_source']}.", "",
         "| condition | new commands | old commands | forgetting (old: base - after) |", "|---|---|---|---|",
         f"| base (old words only, before IV) | {ci(i['base_new'])} | {ci(i['base_old'])} | |",
         f"| stage IV without rehearsal | {ci(i['without_rehearsal_new'])} | {ci(i['without_rehearsal_old'])} | "
         f"{ci(i['without_rehearsal_forgetting'], share=False)} |",
         f"| stage IV with rehearsal | {ci(i['with_rehearsal_new'])} | {ci(i['with_rehearsal_old'])} | "
         f"{ci(i['with_rehearsal_forgetting'], share=False)} |",
         f"| from scratch (all words, stages I-III) | {ci(i['from_scratch_new'])} | {ci(i['from_scratch_old'])} | |",
         "", "Paired Wilcoxon tests over seeds:", ""]
    L += [f"- {k.replace('_', ' ')}: {p(v)}" for k, v in t.items()]
    return L + [""]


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
          "Times are wall seconds on the shared 2-core machine under other people's load: compare within the table "
          "only.", ""]
    return L


def write(dirpath):
    d = Path(dirpath)
    paper, m2m = load_generalisation(d / "paper"), load_generalisation(d / "many_to_many")
    L = ["# Beyond the paper's lexicon (issue 10)", "",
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
    L += stage4_section(load(d / "stage4" / "stage4.json"))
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
    """results/report.md's section on issue 10: the budgets the JSON records, then headline();
    `link` is DIR as seen from results/report.md."""
    d = Path(dirpath)
    paper, m2m = load_generalisation(d / "paper"), load_generalisation(d / "many_to_many")
    budgets = "".join(f" {name}: {g['config']['seeds']} seeds, held-out folds trained up to {g['fold_max_epochs']} "
                      f"epochs per stage, the full run up to {g['config']['max_epochs']}."
                      for name, g in (("Paper lexicon", paper), ("Many-to-many lexicon", m2m)) if g)
    L = ["## Beyond the paper's lexicon (issue 10)", "",
         "Held-out commands, a many-to-many lexicon where the words must choose the action, words learned later and "
         f"the cost of a larger lexicon: [`{link}report.md`]({link}report.md) (made by `scripts/generalise.sh`; "
         "closed-loop nearest-target accuracy, mean [95% t-interval] over seeds, Wilcoxon paired over seeds)." + budgets, ""]
    return L + headline(paper, m2m, load(d / "stage4" / "stage4.json"), load(d / "growth" / "growth.json"), link)


def headline(paper, m2m, s4, growth, link="generalisation/"):
    """A few lines for results/report.md's section on issue 10 (the rest: generalisation/report.md)."""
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


if __name__ == "__main__":
    folder = sys.argv[1] if len(sys.argv) > 1 else "results/generalisation"
    if len(sys.argv) > 2 or not Path(folder).is_dir():
        print(f"lexicon_report: no folder {folder!r} of generalisation results (usage: python -m "
              "grounding_lab.lexicon_report [DIR], a folder scripts/generalise.sh wrote)", file=sys.stderr)
        sys.exit(2)
    print(write(folder))
