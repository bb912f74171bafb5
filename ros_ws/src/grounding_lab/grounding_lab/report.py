"""Turn evaluation numbers into report.md, with the paper's claims beside ours."""
from .provenance import label


def pct(x):
    return f"{100 * x:.1f}%"


def ci(d):
    return f"{pct(d['mean'])} [{pct(d['ci95'][0])}, {pct(d['ci95'][1])}]"


def incompatible_example(r, fig):
    """The incompatible command a dendrogram (fig5, fig6, fig8) was drawn with, as
    "'CHOP HAMMER' seeing KNIFE": built from the run's lexicon by evaluate.dendrograms."""
    words, _, seen = r[fig]["observations"][-1].partition(" (sees ")
    return f"'{words}' seeing {seen.rstrip(')')}"


def write_report(run, r, path):
    c = run.config
    # counts from the run's lexicon (the paper's: 12 targets, 6 per class, 12 + 12 commands)
    n_all = len(run.names)
    n_class = "/".join(sorted({str(sum(run.iterative_of[a] == it for a in run.names)) for it in (True, False)}))
    n2 = len([s for s in run.dataset["sequences"] if s["stage"] == 2])
    n3 = n2 + len([s for s in run.dataset["sequences"] if s["stage"] == 3])
    f4_rows = {k: len(r["fig4"][k]["rows"]) for k in ("iterative", "non_iterative")}
    f7_rows = {k: len(r["fig7"][k]["rows"]) for k in ("iterative", "non_iterative")}
    trials = next(iter(r["incompatible"].values()))["trials_per_seed"]
    L = [f"# Grounding network evaluation: `{r['run']}`", "",
         f"Preset **{r['preset']}** (stage I `{c.stage_one}`), {r['seeds']} seeds, data `{r['data']}` "
         f"({label(r.get('provenance'))})"
         + (" (**synthetic** stand-in data)" if r["synthetic_data"] else "") + f", shipped seed {r['best_seed']} (lowest stage III training MSE; no figure below uses it).", "",
         f"Config: normalisation `{c.normalisation}`, optimizer `{c.optimizer}` (lr {c.learning_rate}"
         + (f", momentum {c.momentum}), " if c.optimizer == "momentum" else f", betas {c.adam_betas}), ")
         + f"motor error weight {c.motor_loss_weight}, "
         f"closed-loop training `{c.closed_loop_training}`, proprioceptive noise {c.proprio_noise}, "
         f"stop at MSE <= {c.mse_threshold}" + (f" and motor MSE <= {c.motor_mse_threshold}" if c.motor_mse_threshold else "")
         + f" or {c.max_epochs} epochs, stage sets {c.stage_sets}, USE/MAKE word target `{c.abstract_word_target}`.", "",
         f"DTW: {r['dtw']}. \"Nearest-target accuracy\": the command's produced trajectory is nearest by DTW to its "
         f"own action's recorded trajectory both among the {n_class} of its class and among all {n_all}.", "",
         "## Convergence (Algorithm 5.1)", "", "| stage | seeds converged | epochs median [min, max] | MSE end (median) | motor MSE end |",
         "|---|---|---|---|---|"]
    for s, v in r["convergence"].items():
        L.append(f"| {s} | {v['seeds_converged']}/{v['seeds']} | {v['epochs_median']:.0f} [{v['epochs_min']}, {v['epochs_max']}] "
                 f"| {v['mse_end_median']:.2e} | {v['motor_mse_end_median']:.2e} |")
    L += ["", f"![convergence]({r['convergence_figure']})", "", "## Sensorimotor mapping (Figs. 4 and 7)", "",
          f"| after | loop | among class | among all {n_all} | both | commands failing in some seed |", "|---|---|---|---|---|---|"]
    for stage in ("after_II", "after_III"):
        for mode in ("open_loop", "closed_loop"):
            a = r["accuracy"][stage][mode]
            L.append(f"| {stage[6:]} | {mode.replace('_', '-')} | {pct(a['among_class'])} | {pct(a['among_all'])} | "
                     f"{pct(a['both'])} | {', '.join(a['failures']) or '-'} |")
    a2, a3 = r["accuracy"]["after_II"]["closed_loop"], r["accuracy"]["after_III"]["closed_loop"]
    L += ["", f"After stage II, {n2} commands (\"CHOP KNIFE\"...); after stage III, {n3} (stage II's and \"USE KNIFE\"...). "
          f"Stage II commands alone after stage III: {pct(r['accuracy']['after_III']['stage_II_commands_after_III'])} "
          f"(among all {n_all}).",
          "", "Per-seed closed-loop accuracy (both criteria):", "",
          "| seed | after II | after III |", "|---|---|---|"]
    for s, x2, x3 in zip(run.seeds, a2["per_seed_both"], a3["per_seed_both"]):
        L.append(f"| {s}{' (shipped)' if s == r['best_seed'] else ''} | {pct(x2)} | {pct(x3)} |")
    f4, f7 = r["fig4"], r["fig7"]
    L += ["", f"Gray-maps (mean over seeds; the darkest cell of a row is its nearest target, marked red): "
          f"after II the diagonal is the row minimum for {f4['iterative']['diagonal_is_row_min_of_mean']}/{f4_rows['iterative']} iterative and "
          f"{f4['non_iterative']['diagonal_is_row_min_of_mean']}/{f4_rows['non_iterative']} non-iterative commands "
          "(paper Fig. 4: 5/6 iterative, PAINT nearest CUT, and 6/6 non-iterative); after III "
          f"{f7['iterative']['diagonal_is_row_min_of_mean']}/{f7_rows['iterative']} and "
          f"{f7['non_iterative']['diagonal_is_row_min_of_mean']}/{f7_rows['non_iterative']} "
          "(paper Fig. 7: 6/6 and 6/6).", "",
          f"![Fig. 4]({f4['figure']})", "", f"![Fig. 7]({f7['figure']})", "",
          "## Word outputs", "", "| after | action word | object word | action word, last step | object word, last step |",
          "|---|---|---|---|---|"]
    for stage in ("after_II", "after_III"):
        w = r["accuracy"][stage]["closed_loop"]["words"]
        L.append(f"| {stage[6:]} | {pct(w['action_word'])} | {pct(w['object_word'])} | {pct(w['action_word_last_step'])} | {pct(w['object_word_last_step'])} |")
    L += ["", "Share of (seed, command, time step) whose arg-max word output is the target word, closed loop.", "",
          "## Incompatible conditions (Figs. 5, 6, 8)", "",
          f"Every action-object pair: {trials} trials per seed and test; a trial follows the seen object when its produced "
          f"trajectory is nearest (DTW, among all {n_all}) to the seen tool's action, the word when nearest to the word's action. "
          "Mean over seeds with a 95% t-interval.", "",
          "| test | follows seen object | follows word | neither | hidden T0 / T5 / T11 nearest the seen object's command |",
          "|---|---|---|---|---|"]
    names = {"noun_after_II": f"noun, after II (e.g. {incompatible_example(r, 'fig5')})",
             "verb_after_II": f"verb, after II (e.g. {incompatible_example(r, 'fig6')})",
             "noun_after_III": f"noun, after III (e.g. {incompatible_example(r, 'fig8')})"}
    for k, v in r["incompatible"].items():
        h = v["hidden_nearest_is_seen_object_command"]
        L.append(f"| {names[k]} | {ci(v['follows_seen_object'])} | {ci(v['follows_word'])} | {ci(v['neither'])} | "
                 f"{pct(h['T0']['mean'])} / {pct(h['T5']['mean'])} / {pct(h['T11']['mean'])} |")
    L += ["", "The paper reports (Sects. 6.3.2, 6.4.2) that in both tests the incompatible command's hidden activations cluster "
          "with the seen object's compatible command: the perceptual input dominates the linguistic one.", ""]
    for key, title in (("fig5", "Fig. 5: incompatible noun after II"), ("fig6", "Fig. 6: incompatible verb after II"),
                       ("fig8", "Fig. 8: incompatible noun after III")):
        f = r[key]
        cc = ", ".join(f"{t} {v:.2f}" for t, v in f["cophenetic_correlation"].items())
        cca = ", ".join(f"{t} {v:.2f}" for t, v in f.get("cophenetic_correlation_all_seeds", {}).items())
        L += [f"**{title}** (top: shipped seed, cophenetic correlation {cc}; bottom: the mean over seeds of the "
              f"distance matrices, {cca}; {f['linkage']} linkage, Euclidean)", "",
              f"![{key}]({f['figure']})", ""]
    p = r["fig9"]
    L += ["## Hidden representations, stage II vs III (Fig. 9)", "",
          f"First three principal components explain {', '.join(pct(x) for x in p['explained_variance_3pc'])} "
          f"({pct(p['explained_variance_3pc_total'])} together) of the shipped seed's hidden activations after stage III "
          f"(all seeds: median {pct(p['explained_variance_3pc_all_seeds']['median'])}, range "
          f"{pct(p['explained_variance_3pc_all_seeds']['min'])}-{pct(p['explained_variance_3pc_all_seeds']['max'])}). "
          f"Mean Euclidean distance between the hidden trajectories of a basic command and its abstract counterpart "
          f"(\"CHOP KNIFE\" vs \"USE KNIFE\"), all seeds: {p['mean_distance_II_vs_III_same_action']:.3f}; between different actions' "
          f"commands: {p['mean_distance_between_different_actions']:.3f} (median per-seed ratio "
          f"{p['ratio_same_over_different_per_seed_median']:.2f}). The paper: II and III activations of the same class almost fully overlap.", "",
          f"![Fig. 9]({p['figure']})", ""]
    path.write_text("\n".join(L))
