"""Dynamic time warping, the one definition used offline and live (docs/network.md, Evaluation).

distance(a, b) = dtaidistance.dtw_ndim.distance_fast on float64 (T, 7) arrays: the square
root of the sum, along the best warping path (steps (1,0), (0,1), (1,1), no window), of the
squared Euclidean distances between matched rows. Trajectories are compared in radians.
"""
import numpy as np
from dtaidistance import dtw_ndim


def distance(a, b):
    a = np.ascontiguousarray(a, dtype=np.float64)
    b = np.ascontiguousarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"DTW needs two (T, D) arrays with the same D, got {a.shape} and {b.shape}")
    return float(dtw_ndim.distance_fast(a, b))


def matrix(produced, targets):
    """produced (..., T, D), targets (M, T, D) -> (..., M) distances."""
    produced = np.asarray(produced, dtype=np.float64)
    flat = produced.reshape(-1, *produced.shape[-2:])
    out = np.array([[distance(p, q) for q in targets] for p in flat])
    return out.reshape(*produced.shape[:-2], len(targets))
