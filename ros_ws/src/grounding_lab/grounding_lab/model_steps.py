"""One step of every model family in numpy, no torch: what the live node runs (grounding_net.live
through numpy_net.load). Each family's torch rollout (grounding_lab.models) is tested equal to
these steps run closed loop (tests/grounding_lab/test_models.py).

step(p, x, carry) -> (outputs, hidden, carry): p one seed's parameters ({name: array}), x the
Jordan layout's input (action words | joints | object words | features | state), carry what
the model keeps from one step to the next within a command (None at its first step).
"""
import numpy as np


def logistic(x):
    return 1.0 / (1.0 + np.exp(-x))


def jordan(p, x, carry=None):
    hidden = logistic(x @ p["w_in"][:-1] + p["w_in"][-1])
    return logistic(hidden @ p["w_out"][:-1] + p["w_out"][-1]), hidden, None


def movement_codes(p):
    """(B, 2K) the transfer model's code of each basic action's movement."""
    w, b, m = p["w_enc"], p["b_enc"], p["_moves"]
    k = w.shape[0] // m.shape[-1]
    v = (m[:, 1:] - m[:, :-1]) * 10.0
    L = v.shape[1] - k + 1
    win = np.concatenate([v[:, i:i + L] for i in range(k)], -1)
    z = win @ w + b
    return np.concatenate([np.tanh(z).mean(1), np.log1p((z * z).mean(1))], -1)


def transfer(p, x, carry=None):
    """The abstract words carried over to the basic words (models/transfer.py), then the Jordan step."""
    if carry is None:
        carry = {"codes": movement_codes(p)}
    B, W, J = p["w_aff"].shape[-1], p["q"].shape[0], p["_moves"].shape[-1]
    A, OF = B + W, p["w_aff"].shape[0] - 1
    a = x[:A]
    z = np.concatenate([x[A + J:A + J + OF], [1.0]]) @ p["w_aff"]
    logp = z - z.max() - np.log(np.exp(z - z.max()).sum())
    bound = float(p["_bound"])
    lg = logp[None] + bound * np.tanh(p["q"] @ carry["codes"].T / bound)
    alpha = np.exp(lg - lg.max(-1, keepdims=True))
    alpha /= alpha.sum(-1, keepdims=True)
    x = np.array(x, float)
    x[:B] = a[:B] + (a[B:A, None] * alpha).sum(0)
    x[B:A] = 0.0
    y, h, _ = jordan(p, x)
    return y, h, carry


def mtrnn(p, x, carry=None):
    """Leaky tanh units with per-unit time constants (models/mtrnn.py); carry: their potential."""
    w, w_out, tau = p["w"], p["w_out"], p["_tau"]
    H = w.shape[-1]
    n_x = w.shape[0] - H
    u = np.zeros(H) if carry is None else carry
    h_prev = np.zeros(H) if carry is None else np.tanh(u)
    pre = np.concatenate([x, [1.0]]) @ w[:n_x] + h_prev @ w[n_x:]
    u = (1 - 1 / tau) * u + (1 / tau) * pre
    h = np.tanh(u)
    return logistic(h @ w_out[:-1] + w_out[-1]), h, u


STEPS = {"jordan": jordan, "transfer": transfer, "mtrnn": mtrnn}
