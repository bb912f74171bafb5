"""Every claim's figure, per seed, for one set of networks (trained or null).

`per_seed(run)` returns {name: (S,) array}. Trained networks and every null model go through
this one function (on top of evaluate.roll_out, the code the report's figures use), so a
difference between them is a difference of the networks, never of the measurement.
All trajectories are closed loop (the net's own motor output fed back, as the robot runs).
"""
import numpy as np

from . import scoring
from .evaluate import CLUSTER_STEPS, compatible_sequences, incompatible_trials, roll_out


def chance(lexicon):
    """A trajectory nearest its own target among all the lexicon's actions, by chance."""
    return 1 / len(lexicon["actions"])


def accuracy(run, stage, seqs, silence=()):
    """(S,) share of commands nearest their own target among their class and among all targets."""
    pats, _, d = roll_out(run, stage, seqs, True, silence)
    s = scoring.nearest_scores(d, pats, run.names, run.iterative_of)
    return (s["correct_all"] & s["correct_class"]).mean(1), s, pats, d


def gray_map_counts(run, s, pats, prefix):
    """Per seed: commands whose own target is the row minimum of their class (the gray-map
    diagonal), iterative and non-iterative; and whether PAINT's row minimum is CUT."""
    out = {}
    for iterative, name in ((True, "iterative"), (False, "non_iterative")):
        rows = [n for n in range(len(pats.names)) if pats.iterative[n] == iterative]
        out[f"{prefix}_diagonal_{name}"] = s["correct_class"][:, rows].sum(1).astype(float)
    if "PAINT" in run.names and "CUT" in run.names and "PAINT" in pats.actions:
        n = pats.actions.index("PAINT")
        cols = [j for j, a in enumerate(run.names) if run.iterative_of[a]]
        # nearest among the iterative targets, as the gray-map row shows it
        nearest = np.asarray(cols)[np.argmin(s["_d"][:, n][:, cols], axis=-1)]
        out[f"{prefix}_PAINT_nearest_CUT"] = (nearest == run.names.index("CUT")).astype(float)
    return out


def conflict_trials(run, abstract=False):
    """Clean conflict: both words name another action-tool pair ("HIT HAMMER", or with
    abstract=True "MAKE NAIL"/"USE HAMMER") while the tool of the sequence is seen."""
    seqs, seen, word = [], [], []
    for a in run.actions:
        tool = run.tool_of[a]
        for b in run.actions:
            if run.tool_of[b] == tool:     # the seen tool's own actions do not conflict with it
                continue
            verb = run.parent_of[b] if abstract else b
            seqs.append(run.command(verb, run.tool_of[b], tool, a))
            seen.append(run.actions.index(a))
            word.append(run.actions.index(b))
    return seqs, np.array(seen), np.array(word)


def trial_figures(run, stage, seqs, seen, word, abstract, prefix):
    """Per seed: trajectory follows the seen object / the words; hidden state at T = 0, 5,
    11 nearest the seen object's compatible command / the words' compatible command."""
    _, roll, d = roll_out(run, stage, seqs, True)
    nearest = d.argmin(-1)
    follows_seen, follows_word = (nearest == seen[None]).mean(1), (nearest == word[None]).mean(1)
    comp = compatible_sequences(run, abstract)
    _, comp_roll, _ = roll_out(run, stage, comp, True)
    comp_actions = [run.actions.index(s["action"]) for s in comp]
    seen_idx = np.array([comp_actions.index(a) for a in seen])
    word_idx = np.array([comp_actions.index(a) for a in word])
    hid_seen, hid_word = [], []
    for t in CLUSTER_STEPS:
        h_inc, h_cmp = roll.hidden[t].numpy(), comp_roll.hidden[t].numpy()
        closest = np.linalg.norm(h_inc[:, :, None] - h_cmp[:, None], axis=-1).argmin(-1)
        hid_seen.append((closest == seen_idx[None]).mean(1))
        hid_word.append((closest == word_idx[None]).mean(1))
    out = {f"{prefix}_follows_seen": follows_seen, f"{prefix}_follows_word": follows_word,
           f"{prefix}_seen_minus_word": follows_seen - follows_word,
           f"{prefix}_hidden_seen": np.mean(hid_seen, 0), f"{prefix}_hidden_word": np.mean(hid_word, 0)}
    for t, x in zip(CLUSTER_STEPS, hid_seen):
        out[f"{prefix}_hidden_seen_T{t}"] = x
    return out


def overlap_ratio(run):
    """Per seed: mean distance between the hidden trajectories of a basic command and its
    abstract counterpart ("CHOP KNIFE", "USE KNIFE"), over the mean distance between
    different actions' commands, after stage III (Fig. 9's overlap, as a number)."""
    seqs2, seqs3 = compatible_sequences(run, False), compatible_sequences(run, True)
    _, roll, _ = roll_out(run, 3, seqs2 + seqs3, True)
    hs = roll.hidden.numpy()                                          # (T, S, 2n, H)
    n = len(seqs2)
    pair = np.linalg.norm(hs[:, :, :n] - hs[:, :, n:], axis=-1).mean((0, 2))
    other = np.mean([np.linalg.norm(hs[:, :, i] - hs[:, :, j], axis=-1).mean(0)
                     for i in range(n) for j in range(n) if i != j], axis=0)
    return pair / other


def word_production(run, stage, prefix):
    """Words silent, each tool seen: per seed share of (command, step) whose arg-max
    action word is the seen tool's action (or, separately, its action or abstract word) and
    whose arg-max object word is the seen tool."""
    seqs = compatible_sequences(run, False)
    _, roll, _ = roll_out(run, stage, seqs, True, ("words",))
    S, N = roll.hidden.shape[1], roll.hidden.shape[2]
    out = roll.layout.outputs
    y = roll.outputs.view(S, -1, N, roll.layout.n_out).numpy()       # (S, T, N, n_out)
    act = y[..., out["action"]].argmax(-1)
    obj = y[..., out["object"]].argmax(-1)
    words, objects = run.dataset["action_words"], run.dataset["object_words"]
    basic = np.array([words.index(s["action"]) for s in seqs])
    abstract = np.array([words.index(run.parent_of[s["action"]]) for s in seqs])
    tool = np.array([objects.index(s["tool"]) for s in seqs])
    return {f"{prefix}_names_action": (act == basic).mean((1, 2)),
            f"{prefix}_names_action_or_abstract": ((act == basic) | (act == abstract)).mean((1, 2)),
            f"{prefix}_names_tool": (obj == tool).mean((1, 2))}


def per_seed(run):
    """{figure name: (S,) array} for every claim, ablation and II-vs-III comparison."""
    seq2, seq3 = compatible_sequences(run, False), compatible_sequences(run, True)
    out = {}
    for stage, seqs, tag in ((2, seq2, "II"), (3, seq2 + seq3, "III")):
        acc, s, pats, d = accuracy(run, stage, seqs)
        s["_d"] = d
        out[f"accuracy_after_{tag}"] = acc
        if tag == "II":
            out.update(gray_map_counts(run, s, pats, "fig4"))
        else:
            idx = [n for n in range(len(seqs)) if seqs[n]["stage"] == 3]
            sub = {k: v[:, idx] for k, v in s.items() if k != "_d"}
            sub["_d"] = d[:, idx]
            pats3 = run.patterns(seq3)
            out.update(gray_map_counts(run, sub, pats3, "fig7"))
            out["accuracy_after_III_abstract"] = (sub["correct_all"] & sub["correct_class"]).mean(1)
            out["accuracy_after_III_basic"] = (s["correct_all"] & s["correct_class"])[:, :len(seq2)].mean(1)
        own = d[:, np.arange(len(seqs)), [run.names.index(a) for a in pats.actions]]
        out[f"own_target_dtw_after_{tag}"] = own.mean(1)
        for silence, name in ((("features",), "language_only"), (("words",), "vision_only"),
                              (("words", "features"), "both_silent")):
            out[f"{name}_accuracy_after_{tag}"] = accuracy(run, stage, seqs, silence)[0]
        out.update(word_production(run, stage, f"words_silent_after_{tag}"))
    out["III_minus_II_accuracy"] = out["accuracy_after_III"] - out["accuracy_after_II"]
    out["III_minus_II_own_target_dtw"] = out["own_target_dtw_after_III"] - out["own_target_dtw_after_II"]
    out["fig4_paper_pattern"] = ((out["fig4_diagonal_iterative"] == 5) & (out["fig4_diagonal_non_iterative"] == 6)
                                 & (out.get("fig4_PAINT_nearest_CUT", 0) == 1)).astype(float)
    out["fig7_paper_pattern"] = ((out["fig7_diagonal_iterative"] == 6)
                                 & (out["fig7_diagonal_non_iterative"] == 6)).astype(float)
    for test, stage, abstract, prefix in (("noun", 2, False, "noun_after_II"), ("verb", 2, False, "verb_after_II"),
                                          ("abstract_noun", 3, True, "noun_after_III")):
        seqs, seen, word = incompatible_trials(run, test)
        out.update(trial_figures(run, stage, seqs, seen, word, abstract, prefix))
    for stage, tag in ((2, "II"), (3, "III")):
        seqs, seen, word = conflict_trials(run)
        out.update(trial_figures(run, stage, seqs, seen, word, False, f"conflict_after_{tag}"))
    out["fig9_overlap_ratio"] = overlap_ratio(run)
    return {k: np.asarray(v, float) for k, v in out.items()}


def confusions(run, stage):
    """After `stage`, every (command, wrong nearest target) pair with the number of seeds
    whose closed-loop movement for the command is nearest (among its class, as the
    gray-map reads) to that other target."""
    seqs = compatible_sequences(run, False) + (compatible_sequences(run, True) if stage == 3 else [])
    pats, _, d = roll_out(run, stage, seqs, True)
    out = []
    for n, name in enumerate(pats.names):
        cols = [j for j, a in enumerate(run.names) if run.iterative_of[a] == pats.iterative[n]]
        nearest = np.asarray(cols)[d[:, n][:, cols].argmin(-1)]
        for j in sorted(set(nearest.tolist())):
            if run.names[j] != pats.actions[n]:
                out.append({"command": name, "nearest": run.names[j], "seeds": int((nearest == j).sum())})
    return sorted(out, key=lambda c: -c["seeds"])
