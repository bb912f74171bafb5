"""What every family's functions pass around: one stage's parameters and stopping record for S
networks, and the helpers that select, repeat and count them (no family code here, so the
family modules and the interface both import it without a circle)."""
from dataclasses import dataclass, field

import numpy as np


@dataclass
class StageParams:
    """One stage's result for S networks: their parameters and per-network stopping record."""
    params: dict
    epochs: np.ndarray
    converged: np.ndarray
    mse_start: np.ndarray = None
    mse_end: np.ndarray = None
    motor_mse_end: np.ndarray = None
    curve: np.ndarray = field(default=None)


def n_params(params, trained_only=True):
    """Parameters of one network (one seed): every tensor's size past the seed dimension.
    Buffers (names starting with '_', data the model keeps such as recorded movements) are not
    parameters."""
    return int(sum(v[0].numel() for k, v in params.items() if not (trained_only and k.startswith("_"))))


def select(params, rows):
    return {k: v[rows] for k, v in params.items()}


def repeat(params, n):
    return {k: v.repeat(n, *([1] * (v.dim() - 1))) for k, v in params.items()}


def to(params, dtype):
    return {k: v.to(dtype) for k, v in params.items()}
