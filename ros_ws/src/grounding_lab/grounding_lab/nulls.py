"""Null models: networks that should NOT show a claim, evaluated by the same code.

- untrained: every seed's initial weights (U[-0.1, 0.1]) stand in for every stage;
- stage I only: the weights after stage I stand in for II and III;
- shuffled labels: stages II and III trained with the words moved to other sequences
  (a derangement within stage II and another within stage III: every sequence keeps its
  joints, tool, features and targets other than the words, and hears another sequence's
  command). Training starts from the trained networks' own stage I weights, so seed k of the
  null and of the trained network differ only in what the words said in II and III.
"""
import copy

import numpy as np

NULLS = ("untrained", "stage_I_only", "shuffled_labels")


def derangement(n, rng):
    """A uniformly drawn permutation of range(n) with no fixed point (rejection sampling)."""
    while True:
        p = rng.permutation(n)
        if not np.any(p == np.arange(n)):
            return p


def shuffle_labels(dataset, seed):
    """A copy of dataset whose stage II and stage III sequences hear each other's words."""
    rng = np.random.default_rng(seed)
    out = copy.deepcopy(dataset)
    seqs = out["sequences"]
    for stage in (2, 3):
        idx = [i for i, s in enumerate(seqs) if s["stage"] == stage]
        words = [(dataset["sequences"][i]["action_word"], dataset["sequences"][i]["object_word"]) for i in idx]
        perm = derangement(len(idx), rng)
        for i, j in zip(idx, perm):
            seqs[i]["action_word"], seqs[i]["object_word"] = words[j]
    out["label_shuffle_seed"] = int(seed)
    return out


def stand_in_stages(weights, n_stages=3):
    """Checkpoint stage entries that all hold one (w_in, w_out): a null used at every stage."""
    w_in, w_out = weights
    return [{"w_in": w_in.double(), "w_out": w_out.double()} for _ in range(n_stages)]
