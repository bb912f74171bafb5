"""The one place that turns a seed number into random numbers."""
import random

import numpy as np
import torch


def set_seed(seed):
    """Seed the global generators (numpy, random, torch) for code that uses them."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def generator(seed):
    """A private torch generator: weight init and noise never touch global state."""
    return torch.Generator().manual_seed(int(seed))


def init_weights(seeds, hidden, init_range, dtype, n_in=56, n_out=49):
    """W_in (S, n_in+1, H), W_out (S, H+1, n_out) ~ U[-r, r]; seed k draws the same numbers
    whether it is trained alone or among others."""
    w_in, w_out = [], []
    for s in seeds:
        g = generator(s)
        w_in.append((torch.rand(n_in + 1, hidden, generator=g, dtype=torch.float64) * 2 - 1) * init_range)
        w_out.append((torch.rand(hidden + 1, n_out, generator=g, dtype=torch.float64) * 2 - 1) * init_range)
    return torch.stack(w_in).to(dtype), torch.stack(w_out).to(dtype)
