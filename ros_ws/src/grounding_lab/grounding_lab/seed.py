"""Seeds for training: weight initialisation and the proprioceptive-noise stream.

Both come from private torch generators, so no global random state is read or changed.
(synthetic.py draws its fixed joint map from its own numpy generator, seed 0.)
"""
import torch


def generator(seed):
    """A private torch generator: weight init and noise never touch global state."""
    return torch.Generator().manual_seed(int(seed))


def init_weights(seeds, hidden, init_range, dtype, n_in=None, n_out=None):
    """W_in (S, n_in+1, H), W_out (S, H+1, n_out) ~ U[-r, r]; seed k draws the same numbers
    whether it is trained alone or among others. n_in, n_out: the lexicon's (data.Layout;
    default: the default lexicon's)."""
    if n_in is None or n_out is None:
        from .data import default_layout
        n_in, n_out = default_layout().n_in, default_layout().n_out
    w_in, w_out = [], []
    for s in seeds:
        g = generator(s)
        w_in.append((torch.rand(n_in + 1, hidden, generator=g, dtype=torch.float64) * 2 - 1) * init_range)
        w_out.append((torch.rand(hidden + 1, n_out, generator=g, dtype=torch.float64) * 2 - 1) * init_range)
    return torch.stack(w_in).to(dtype), torch.stack(w_out).to(dtype)
