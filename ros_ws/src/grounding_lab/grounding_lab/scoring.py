"""Run trained weights on commands and score the produced trajectories by DTW.

Shared by training (to pick the best seed) and evaluation; never called inside the
training loop.
"""
import numpy as np
import torch

from . import bptt, dtw
from .data import denormalise


def reference_targets(dataset):
    """The basic actions' recorded trajectories (13, 7) rad each, lexicon order, from stage II."""
    names = [a["name"] for a in dataset["lexicon"]["actions"]]
    by_action = {s["action"]: s for s in dataset["sequences"] if s["stage"] == 2}
    missing = [n for n in names if n not in by_action]
    if missing:
        raise ValueError(f"dataset has no stage II sequence for {missing}")
    return names, np.array([by_action[n]["joints_rad"] for n in names], dtype=np.float64)


def run(w_in, w_out, patterns, closed_loop):
    with torch.no_grad():
        return bptt.forward(w_in, w_out, patterns.static.to(w_in.dtype), patterns.joints.to(w_in.dtype), closed_loop,
                            layout=patterns.layout)


def produced_rad(rollout, patterns, lower, upper):
    """(S, N, 13, J) rad: the recorded start row, then the 12 motor outputs de-normalised (Eq. 5)."""
    S, N = rollout.hidden.shape[1], rollout.hidden.shape[2]
    layout = rollout.layout
    motor = rollout.outputs.view(S, -1, N, layout.n_out)[..., layout.out_joints].transpose(1, 2).double().numpy()
    start = np.broadcast_to(patterns.joints[:, 0].numpy()[None, :, None],
                            (motor.shape[0], motor.shape[1], 1, layout.n_joint))
    return denormalise(np.concatenate([start, motor], axis=2), lower, upper)


def nearest_scores(distances, patterns, action_names, iterative_of):
    """distances (S, N, A), A the lexicon's actions. Returns dict of (S, N) arrays: nearest
    index among all A, correct among all A, correct among the actions of the command's class."""
    truth = np.array([action_names.index(a) for a in patterns.actions])
    nearest_all = distances.argmin(-1)
    same_class = np.array([[iterative_of[a] == iterative_of[b] for b in action_names] for a in patterns.actions])
    masked = np.where(same_class[None], distances, np.inf)
    return {"nearest": nearest_all, "correct_all": nearest_all == truth[None],
            "correct_class": masked.argmin(-1) == truth[None]}


def closed_loop_accuracy(w_in, w_out, patterns, dataset, lower, upper):
    """Per-seed share of commands nearest (DTW, among their class and among all the actions) to their own target."""
    names, targets = reference_targets(dataset)
    iterative_of = {a["name"]: a["iterative"] for a in dataset["lexicon"]["actions"]}
    produced = produced_rad(run(w_in, w_out, patterns, True), patterns, lower, upper)
    distances = dtw.matrix(produced, targets)
    s = nearest_scores(distances, patterns, names, iterative_of)
    s["margin"] = worst_margin(distances, patterns, names)
    return (s["correct_all"] & s["correct_class"]).mean(1), s


def worst_margin(distances, patterns, action_names):
    """(S,) per seed, over its commands, the smallest ratio of the nearest other target's DTW
    to the own target's: above 1 every command is right, and the larger, the more a small
    disturbance (the robot's tracking, live) can be absorbed before an answer flips."""
    truth = np.array([action_names.index(a) for a in patterns.actions])
    rows = np.arange(len(truth))
    own = distances[:, rows, truth]
    others = distances.copy()
    others[:, rows, truth] = np.inf
    return (others.min(-1) / np.maximum(own, 1e-12)).min(-1)
