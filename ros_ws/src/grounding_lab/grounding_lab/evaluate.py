"""grounding_evaluate runs/NAME: the paper's Sect. 6 analyses on a trained run.

Writes runs/NAME/report.md, runs/NAME/evaluation.json and PNG figures (Figs. 4-9 analogues).
Everything is computed from the checkpoint; nothing here runs during training.
"""
import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402
from scipy.cluster import hierarchy  # noqa: E402
from scipy.spatial.distance import pdist  # noqa: E402

from . import checkpoint, dtw, scoring  # noqa: E402
from .config import Config  # noqa: E402
from .data import DatasetError, load_dataset  # noqa: E402
from .patterns import build_patterns  # noqa: E402
from .report import write_report  # noqa: E402

LINKAGE = "average"
CLUSTER_STEPS = (0, 5, 11)


class Run:
    """A run folder's checkpoint, dataset and derived lookups."""

    def __init__(self, run_dir, data_path=None, blob=None, dataset=None):
        """From a run folder's checkpoint.pt, or (blob, dataset) in memory: blob needs
        config, normalisation, seeds, best_seed and stages[k] = {"w_in", "w_out"}."""
        self.dir = Path(run_dir) if run_dir is not None else None
        self.blob = checkpoint.read(self.dir / "checkpoint.pt") if blob is None else blob
        self.config = Config.from_dict(self.blob["config"])
        self.dataset = dataset if dataset is not None else load_dataset(data_path or self.config.data_path)
        if blob is None:
            checkpoint.read(self.dir / "checkpoint.pt", self.dataset["lexicon"])   # same lexicon?
        self.lower = np.array(self.blob["normalisation"]["lower"])
        self.upper = np.array(self.blob["normalisation"]["upper"])
        self.seeds = self.blob["seeds"]
        self.best = self.blob["best_seed"]
        self.actions = [a["name"] for a in self.dataset["lexicon"]["actions"]]
        self.tool_of = {a["name"]: a["tool"] for a in self.dataset["lexicon"]["actions"]}
        self.parent_of = {a["name"]: a["abstract"] for a in self.dataset["lexicon"]["actions"]}
        self.iterative_of = {a["name"]: a["iterative"] for a in self.dataset["lexicon"]["actions"]}
        self.names, self.targets = scoring.reference_targets(self.dataset)

    def weights(self, stage):
        st = self.blob["stages"][stage - 1]
        return st["w_in"].double(), st["w_out"].double()

    def patterns(self, sequences):
        cfg = Config.from_dict(dict(self.blob["config"], dtype="float64"))
        return build_patterns(self.dataset, sequences, cfg, self.lower, self.upper)

    def command(self, action_word, object_word, tool, action):
        """A sequence dict for any command; its target trajectory is `action`'s."""
        ref = next(s for s in self.dataset["sequences"] if s["stage"] == 2 and s["action"] == action)
        stage = 3 if action_word in self.dataset["lexicon"]["abstract_words"] else 2
        return dict(ref, stage=stage, action_word=action_word, object_word=object_word, tool=tool,
                    features=self.dataset["features"][tool], action=action)


# Input groups an ablation can silence (set to 0 on every step), by data.Layout slice name.
SILENCE = {"words": ("in_action", "in_object"), "features": ("in_features",)}


def roll_out(run, stage, sequences, closed_loop, silence=()):
    """Every seed's network on `sequences` after `stage` (the network, not the simulator):
    patterns, rollout and the produced joints in radians; `silence` zeroes input groups."""
    w_in, w_out = run.weights(stage)
    pats = run.patterns(sequences)
    for group in silence:
        for cols in SILENCE[group]:
            pats.static[:, getattr(pats.layout, cols)] = 0.0
    rollout = scoring.run(w_in, w_out, pats, closed_loop)
    produced = scoring.produced_rad(rollout, pats, run.lower, run.upper)
    distances = dtw.matrix(produced, run.targets)                       # (S, N, actions)
    return pats, rollout, distances


def interval(shares):
    """mean and 95% t-interval over seeds."""
    shares = np.asarray(shares, float)
    m = float(shares.mean())
    if len(shares) < 2 or shares.std() == 0:
        return {"mean": m, "ci95": [m, m]}
    half = stats.t.ppf(0.975, len(shares) - 1) * shares.std(ddof=1) / np.sqrt(len(shares))
    return {"mean": m, "ci95": [max(0.0, m - half), min(1.0, m + half)]}


def accuracy(run, stage, sequences):
    out = {}
    for mode, closed in (("open_loop", False), ("closed_loop", True)):
        pats, rollout, d = roll_out(run, stage, sequences, closed)
        s = scoring.nearest_scores(d, pats, run.names, run.iterative_of)
        both = s["correct_all"] & s["correct_class"]
        out[mode] = {"among_class": float(s["correct_class"].mean()), "among_all": float(s["correct_all"].mean()),
                     "both": float(both.mean()), "per_seed_both": both.mean(1).tolist(),
                     "failures": sorted({pats.names[n] for n in range(len(pats.names)) if not both[:, n].all()})}
        if closed:
            out["closed_loop"]["words"] = word_accuracy(run, rollout, pats, sequences)
            out["_distances"] = d
            out["_patterns"] = pats
    return out


def word_accuracy(run, rollout, pats, sequences):
    """Share of (seed, command, step) whose action/object word output's argmax is a target word."""
    S, N = rollout.hidden.shape[1], rollout.hidden.shape[2]
    out = pats.layout.outputs
    y = rollout.outputs.view(S, -1, N, pats.layout.n_out).numpy()
    act = y[..., out["action"]].argmax(-1)                            # (S, T, N)
    obj = y[..., out["object"]].argmax(-1)
    ta = pats.targets[:, out["action"]].numpy()                       # (N, action words), 1 at the target word(s)
    to = pats.targets[:, out["object"]].numpy()
    ok_a = np.take_along_axis(np.broadcast_to(ta[None, None], (*act.shape, ta.shape[-1])), act[..., None], -1)[..., 0] > 0.5
    ok_o = np.take_along_axis(np.broadcast_to(to[None, None], (*obj.shape, to.shape[-1])), obj[..., None], -1)[..., 0] > 0.5
    return {"action_word": float(ok_a.mean()), "object_word": float(ok_o.mean()),
            "action_word_last_step": float(ok_a[:, -1].mean()), "object_word_last_step": float(ok_o[:, -1].mean())}


def incompatible_trials(run, test):
    """(sequences, seen-object action, word action) for every action-object pair of a test."""
    seqs, seen, word = [], [], []
    for a in run.actions:
        tool = run.tool_of[a]
        # Only actions of another tool conflict with the seen one (in a many-to-many lexicon
        # the KNIFE's SLICE is as compatible with the KNIFE as its CHOP).
        if test == "verb":
            others = [(v, tool, v) for v in run.actions if run.tool_of[v] != tool]
        else:
            verb = a if test == "noun" else run.parent_of[a]
            others = [(verb, run.tool_of[b], b) for b in run.actions if run.tool_of[b] != tool]
        for verb, obj, word_action in others:
            seqs.append(run.command(verb, obj, tool, a))
            seen.append(run.actions.index(a))
            word.append(run.actions.index(word_action))
    return seqs, np.array(seen), np.array(word)


def incompatible(run, stage, test):
    seqs, seen, word = incompatible_trials(run, test)
    _, rollout, d = roll_out(run, stage, seqs, True)
    nearest = d.argmin(-1)                                              # (S, trials)
    follows_seen, follows_word = (nearest == seen[None]).mean(1), (nearest == word[None]).mean(1)
    hidden_test = hidden_nearest_compatible(run, stage, test, rollout, seqs)
    return {"trials_per_seed": len(seqs), "follows_seen_object": interval(follows_seen),
            "follows_word": interval(follows_word), "neither": interval(1 - follows_seen - follows_word),
            "hidden_nearest_is_seen_object_command": hidden_test}


def compatible_sequences(run, abstract):
    stage = 3 if abstract else 2
    return [s for s in run.dataset["sequences"] if s["stage"] == stage]


def hidden_nearest_compatible(run, stage, test, rollout, seqs):
    """Share of incompatible trials whose hidden vector at T is nearest (Euclidean) to the
    compatible command of the seen object rather than to any other compatible command."""
    comp = compatible_sequences(run, test == "abstract_noun")
    _, comp_roll, _ = roll_out(run, stage, comp, True)
    comp_actions = [s["action"] for s in comp]
    seen_idx = np.array([comp_actions.index(s["action"]) for s in seqs])
    out = {}
    for t in CLUSTER_STEPS:
        h_inc = rollout.hidden[t].numpy()                             # (S, trials, H)
        h_cmp = comp_roll.hidden[t].numpy()                           # (S, commands, H)
        dist = np.linalg.norm(h_inc[:, :, None] - h_cmp[:, None], axis=-1)
        out[f"T{t}"] = interval((dist.argmin(-1) == seen_idx[None]).mean(1))
    return out


def dendrograms(run, stage, test, path):
    """Figs. 5, 6, 8: the shipped seed's hidden activations at T = 0, 5, 11 for the iterative
    compatible commands plus an incompatible one built on the first action and its tool (the
    paper's lexicon: its six, and CHOP/KNIFE)."""
    k = run.seeds.index(run.best)
    comp = [s for s in compatible_sequences(run, test == "abstract_noun") if s["iterative"]]
    first = run.actions[0]
    # The conflicting words come from the other actions of the first action's class (those
    # with another tool), a quarter and three quarters of the way through them: in the
    # paper's lexicon HIT (its HAMMER) and DRAW.
    same = [a for a in run.actions if run.iterative_of[a] == run.iterative_of[first]
            and run.tool_of[a] != run.tool_of[first]]
    noun_action, verb_action = same[len(same) // 4], same[3 * len(same) // 4]
    if test == "verb":
        extra = run.command(verb_action, run.tool_of[first], run.tool_of[first], first)             # DRAW KNIFE
    elif test == "noun":
        extra = run.command(first, run.tool_of[noun_action], run.tool_of[first], first)             # CHOP HAMMER
    else:
        extra = run.command(run.parent_of[first], run.tool_of[noun_action], run.tool_of[first], first)  # USE HAMMER
    seqs = comp + [extra]
    pats, rollout, _ = roll_out(run, stage, seqs, True)
    labels = [n + (" (sees " + extra["tool"] + ")" if i == len(seqs) - 1 else "") for i, n in enumerate(pats.names)]
    fig, axes = plt.subplots(2, 3, figsize=(15, 9))
    coph, coph_all = {}, {}
    for ax, ax_all, t in zip(axes[0], axes[1], CLUSTER_STEPS):
        h = rollout.hidden[t, k].numpy()
        z = hierarchy.linkage(h, method=LINKAGE, metric="euclidean")
        coph[f"T{t}"] = float(hierarchy.cophenet(z, pdist(h))[0])
        hierarchy.dendrogram(z, labels=labels, ax=ax, orientation="right", color_threshold=0)
        ax.set_title(f"shipped seed {run.best}, hidden units T = {t}\ncophenetic r = {coph[f'T{t}']:.2f}")
        ax.set_xlabel("Euclidean distance")
        # All seeds: hidden units are not aligned across seeds, distances are; cluster the
        # mean over seeds of the pairwise distance matrices.
        mean_d = np.mean([pdist(rollout.hidden[t, s].numpy()) for s in range(len(run.seeds))], axis=0)
        z_all = hierarchy.linkage(mean_d, method=LINKAGE)
        coph_all[f"T{t}"] = float(hierarchy.cophenet(z_all, mean_d)[0])
        hierarchy.dendrogram(z_all, labels=labels, ax=ax_all, orientation="right", color_threshold=0)
        ax_all.set_title(f"mean distance over {len(run.seeds)} seeds, T = {t}\ncophenetic r = {coph_all[f'T{t}']:.2f}")
        ax_all.set_xlabel("mean Euclidean distance")
    what = {"noun": "incompatible noun", "verb": "incompatible verb", "abstract_noun": "incompatible noun (abstract word)"}
    fig.suptitle(f"{what[test]} condition, after stage {'II' if stage == 2 else 'III'}, "
                 f"{LINKAGE} linkage, closed loop")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return {"figure": path.name, "observations": labels, "linkage": LINKAGE, "cophenetic_correlation": coph,
            "cophenetic_correlation_all_seeds": coph_all}


def gray_maps(run, d, pats, title, path):
    """Figs. 4, 7: mean and standard deviation over seeds of the DTW distance between each
    command's produced trajectory (rows) and each target (columns), per action class."""
    fig, axes = plt.subplots(3, 2, figsize=(11, 14))
    summary = {}
    k = run.seeds.index(run.best)
    for col, iterative in enumerate((True, False)):
        rows = [n for n in range(len(pats.names)) if pats.iterative[n] == iterative]
        cols = [j for j, a in enumerate(run.names) if run.iterative_of[a] == iterative]
        sub = d[:, rows][:, :, cols]
        mean, std, shipped = sub.mean(0), sub.std(0), sub[k]
        panels = ((mean, f"mean over {len(run.seeds)} seeds"), (std, "std over seeds"), (shipped, f"shipped seed {run.best}"))
        for row, (m, name) in enumerate(panels):
            ax = axes[row, col]
            im = ax.imshow(m, cmap="gray", interpolation="nearest")
            ax.set_xticks(range(len(cols)), [run.names[j] for j in cols], rotation=45, ha="right")
            ax.set_yticks(range(len(rows)), [pats.names[n] for n in rows])
            for i in range(m.shape[0]):
                for j in range(m.shape[1]):
                    ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", fontsize=7,
                            color="red" if (row != 1 and j == m[i].argmin()) else "tab:blue")
            ax.set_title(f"{'iterative' if iterative else 'non-iterative'}: DTW {name} (rad)")
            ax.set_xlabel("target trajectory")
            ax.set_ylabel("command (produced, closed loop)")
            fig.colorbar(im, ax=ax, fraction=0.046)
        summary["iterative" if iterative else "non_iterative"] = {
            "rows": [pats.names[n] for n in rows], "cols": [run.names[j] for j in cols],
            "mean": mean.round(4).tolist(), "std": std.round(4).tolist(),
            "diagonal_is_row_min_of_mean": int(sum(mean[i].argmin() == i for i in range(len(rows)))),
            "shipped_seed": run.best, "shipped_seed_values": shipped.round(4).tolist(),
            "diagonal_is_row_min_shipped_seed": int(sum(shipped[i].argmin() == i for i in range(len(rows))))}
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    summary["figure"] = path.name
    return summary


def pca_figure(run, path):
    """Fig. 9: the shipped seed's final-net hidden activations (all steps) for the stage II and
    stage III commands in the space of the first three principal components."""
    k = run.seeds.index(run.best)
    seqs2, seqs3 = compatible_sequences(run, False), compatible_sequences(run, True)
    _, roll, _ = roll_out(run, 3, seqs2 + seqs3, True)
    n = len(seqs2)
    h = roll.hidden[:, k].numpy()                                     # (T, 2n, H)
    flat = h.transpose(1, 0, 2).reshape(-1, h.shape[-1])
    centred = flat - flat.mean(0)
    _, sv, vt = np.linalg.svd(centred, full_matrices=False)
    explained = (sv ** 2 / (sv ** 2).sum())
    pcs = (centred @ vt[:3].T).reshape(2 * n, -1, 3)
    fig = plt.figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")
    groups = [("Training II iterative", 0, True, "red"), ("Training II non-iterative", 0, False, "blue"),
              ("Training III iterative", n, True, "green"), ("Training III non-iterative", n, False, "black")]
    seqs = seqs2 + seqs3
    for label, offset, iterative, colour in groups:
        idx = [offset + i for i in range(n) if seqs[offset + i]["iterative"] == iterative]
        p = pcs[idx].reshape(-1, 3)
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], c=colour, label=label, s=14, marker="o" if offset == 0 else "^")
    ax.set_xlabel(f"PC1 ({explained[0]:.0%})")
    ax.set_ylabel(f"PC2 ({explained[1]:.0%})")
    ax.set_zlabel(f"PC3 ({explained[2]:.0%})")
    ax.legend(fontsize=8)
    ax.set_title(f"hidden activations after stage III, seed {run.best}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    # Overlap across seeds: distance between "CHOP KNIFE" and "USE KNIFE" hidden trajectories,
    # against the distance between different actions' stage II trajectories.
    hs = roll.hidden.numpy()                                          # (T, S, 2n, H)
    per_seed_3pc = []
    for s in range(hs.shape[1]):
        x = hs[:, s].transpose(1, 0, 2).reshape(-1, hs.shape[-1])
        sv_s = np.linalg.svd(x - x.mean(0), compute_uv=False)
        per_seed_3pc.append(float((sv_s[:3] ** 2).sum() / (sv_s ** 2).sum()))
    pair = np.linalg.norm(hs[:, :, :n] - hs[:, :, n:], axis=-1).mean((0, 2))
    other = np.mean([np.linalg.norm(hs[:, :, i] - hs[:, :, j], axis=-1).mean(0)
                     for i in range(n) for j in range(n) if i != j], axis=0)
    return {"figure": path.name, "explained_variance_3pc": explained[:3].round(4).tolist(),
            "explained_variance_3pc_total": float(explained[:3].sum()),
            "explained_variance_3pc_all_seeds": {"median": float(np.median(per_seed_3pc)),
                                                 "min": min(per_seed_3pc), "max": max(per_seed_3pc)},
            "mean_distance_II_vs_III_same_action": interval(pair)["mean"],
            "mean_distance_between_different_actions": float(np.mean(other)),
            "ratio_same_over_different_per_seed_median": float(np.median(pair / other))}


def convergence(run):
    out = {}
    for i, st in enumerate(run.blob["stages"], start=1):
        ep, conv = np.array(st["epochs"]), np.array(st["converged"])
        out[str(i)] = {"seeds_converged": int(conv.sum()), "seeds": len(conv),
                       "epochs_median": float(np.median(ep)), "epochs_min": int(ep.min()), "epochs_max": int(ep.max()),
                       "mse_end_median": float(np.median(st["mse_end"])),
                       "motor_mse_end_median": float(np.median(st["motor_mse_end"]))}
    return out


def convergence_figure(run, path):
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
    for ax, (i, st) in zip(axes, enumerate(run.blob["stages"], start=1)):
        c = st["curve"].numpy()
        x = np.arange(len(c)) * 10
        ax.semilogy(x, c, color="gray", alpha=0.4, lw=0.8)
        ax.semilogy(x, np.median(c, 1), color="k", lw=2, label="median")
        ax.axhline(run.config.mse_threshold, color="r", ls="--", lw=1, label="threshold")
        ax.set_title(f"stage {i}")
        ax.set_xlabel("epoch")
    axes[0].set_ylabel("MSE (trained outputs)")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def evaluate(run_dir, data_path=None):
    run = Run(run_dir, data_path)
    r = {"run": str(run_dir), "preset": run.config.preset, "data": str(data_path or run.config.data_path),
         "synthetic_data": bool(run.dataset.get("synthetic", False)), "seeds": len(run.seeds), "best_seed": run.best,
         "dtw": "dtaidistance.dtw_ndim.distance_fast, float64 (13, 7) radians: sqrt of the summed squared "
                "Euclidean row distances along the best warping path, no window",
         "convergence": convergence(run), "convergence_figure": convergence_figure(run, run.dir / "convergence.png")}
    seq2, seq3 = compatible_sequences(run, False), compatible_sequences(run, True)
    acc2 = accuracy(run, 2, seq2)
    acc3 = accuracy(run, 3, seq2 + seq3)
    r["fig4"] = gray_maps(run, acc2.pop("_distances"), acc2.pop("_patterns"),
                          "After stage II: DTW of produced vs target joints (cf. paper Fig. 4)", run.dir / "fig4_dtw_after_II.png")
    d3, p3 = acc3.pop("_distances"), acc3.pop("_patterns")
    idx3 = [n for n in range(len(p3.names)) if p3.stage[n] == 3]
    p3_only = run.patterns(seq3)
    r["fig7"] = gray_maps(run, d3[:, idx3], p3_only,
                          "After stage III: DTW of the abstract commands vs targets (cf. paper Fig. 7)", run.dir / "fig7_dtw_after_III.png")
    acc3["stage_II_commands_after_III"] = float(scoring.nearest_scores(d3[:, :len(seq2)], run.patterns(seq2), run.names, run.iterative_of)["correct_all"].mean())
    r["accuracy"] = {"after_II": acc2, "after_III": acc3}
    r["incompatible"] = {"noun_after_II": incompatible(run, 2, "noun"), "verb_after_II": incompatible(run, 2, "verb"),
                         "noun_after_III": incompatible(run, 3, "abstract_noun")}
    r["fig5"] = dendrograms(run, 2, "noun", run.dir / "fig5_noun_after_II.png")
    r["fig6"] = dendrograms(run, 2, "verb", run.dir / "fig6_verb_after_II.png")
    r["fig8"] = dendrograms(run, 3, "abstract_noun", run.dir / "fig8_noun_after_III.png")
    r["fig9"] = pca_figure(run, run.dir / "fig9_pca_II_vs_III.png")
    r["provenance"] = run.blob.get("provenance")        # the training's: data set sha256, build, commit
    (run.dir / "evaluation.json").write_text(json.dumps(r, indent=2))
    write_report(run, r, run.dir / "report.md")
    return r


def main(argv=None):
    p = argparse.ArgumentParser(description="Evaluate a trained run (paper Sect. 6) -> report.md, figures, JSON.")
    p.add_argument("run", help="run folder written by grounding_train")
    p.add_argument("--data", help="dataset file (default: the one the run was trained on)")
    a = p.parse_args(argv)
    try:
        r = evaluate(a.run, a.data)
    except (checkpoint.CheckpointError, DatasetError) as e:
        p.exit(2, f"grounding_evaluate: {e}\n")
    c2, c3 = r["accuracy"]["after_II"]["closed_loop"], r["accuracy"]["after_III"]["closed_loop"]
    print(f"closed-loop nearest-target accuracy: after II {c2['both']:.3f}, after III {c3['both']:.3f}")
    print(f"wrote {Path(a.run) / 'report.md'}")


if __name__ == "__main__":
    main()
