"""Sequences as training tensors: the torch side of data.py."""
from dataclasses import dataclass, field

import numpy as np
import torch

from .data import Layout, action_word_target, command_name, input_vector, normalise, one_hot


@dataclass
class Patterns:
    """N sequences as tensors; names/actions/tools/iterative/stage describe each row."""
    static: torch.Tensor    # (N, n_in + 1) words + features + bias
    joints: torch.Tensor    # (N, 13, J) normalised joint rows 0..12
    targets: torch.Tensor   # (N, n_out) non-motor targets (constant over time)
    mask: torch.Tensor      # (N, n_out) 1 where the output carries an error
    names: list
    actions: list
    tools: list
    iterative: list
    stage: list
    layout: Layout = field(default=None)    # the dataset's (data.Layout.of)


def build_patterns(dataset, sequences, config, lower, upper):
    dtype = getattr(torch, config.dtype)
    layout = Layout.of(dataset)
    out = layout.outputs
    static, joints, targets, mask = [], [], [], []
    for s in sequences:
        static.append(input_vector(dataset, s["action_word"], s["object_word"], s["tool"], layout))
        joints.append(normalise(s["joints_rad"], lower, upper))
        t = np.zeros(layout.n_out)
        t[out["action"]] = action_word_target(dataset, s, config)
        t[out["object"]] = one_hot(dataset["object_words"], s["tool"]) if s["stage"] > 1 else 0.0
        t[out["features"]] = dataset["features"][s["tool"]]
        targets.append(t)
        m = np.zeros(layout.n_out)
        for group in config.trained_outputs[s["stage"] - 1]:
            m[out[group]] = 1.0
        mask.append(m)
    as_t = lambda a: torch.tensor(np.asarray(a), dtype=dtype)
    return Patterns(as_t(static), as_t(joints), as_t(targets), as_t(mask),
                    names=[command_name(s) for s in sequences], actions=[s["action"] for s in sequences],
                    tools=[s["tool"] for s in sequences], iterative=[bool(s["iterative"]) for s in sequences],
                    stage=[s["stage"] for s in sequences], layout=layout)
