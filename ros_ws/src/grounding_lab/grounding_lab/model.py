"""The Jordan P-RNN (Sect. 4.2.1): the one statement of what the network computes.

`forward` is one step; `rollout` runs it for 12 steps over S seeds x N sequences, with
the state units (and, in closed loop, the proprioception) fed back from the motor output.
Both are plain differentiable torch: the reference trainer and the autograd baseline take
their gradient through `rollout`, and the fast trainers (bptt.py, fused.py) are tested
against it. The live node runs the same step in numpy (numpy_net.step, tested equal).
JordanNet is one seed of it as a stepping module, for evaluation and tests.
"""
import torch

from .data import STEPS, default_layout


def forward(w_in, w_out, x):
    """x (..., n_in) -> (outputs (..., n_out), hidden (..., H)); logistic units, bias rows last.
    One seed's w_in (n_in+1, H), w_out (H+1, n_out) with any x; or S seeds' (S, n_in+1, H),
    (S, H+1, n_out) with x (S, N, n_in). Sizes: data.Layout."""
    hidden = torch.sigmoid(x @ w_in[..., :-1, :] + _bias_row(w_in))
    outputs = torch.sigmoid(hidden @ w_out[..., :-1, :] + _bias_row(w_out))
    return outputs, hidden


def _bias_row(w):
    # One seed's (in, out) weights: the row itself; (S, in, out): (S, 1, out), to broadcast over N.
    return w[-1] if w.dim() == 2 else w[..., -1:, :]


def rollout(w_in, w_out, static, joint_rows, closed_loop, noise=None, classic=False, layout=None):
    """S seeds x N sequences for STEPS steps -> (outputs (T, S, N, n_out), hidden (T, S, N, H)).

    w_in (S, n_in+1, H), w_out (S, H+1, n_out); static (N, n_in+1): words, features, bias (joints
    and state 0); joint_rows (N, 13, J) normalised; layout: data.Layout (default lexicon's).
    Teacher forcing reads row t at step t; closed
    loop reads row 0, then its own motor output. noise (T, S, N, 7) is added to the joints
    read. classic: the fed-back units are plain inputs (Jordan's original training), so no
    gradient flows back through them; otherwise the gradient runs through all 12 steps.
    """
    layout = layout or default_layout()
    IN_JOINTS, IN_STATE, N_IN, J = layout.in_joints, layout.in_state, layout.n_in, layout.n_joint
    S, N = w_in.shape[0], static.shape[0]
    x = static[:, :N_IN].expand(S, N, N_IN)
    state = torch.full((S, N, J), 0.5, dtype=w_in.dtype)
    joints = joint_rows[:, 0].expand(S, N, J)
    outs, hids = [], []
    for t in range(STEPS):
        read = joints if noise is None else joints + noise[t]
        x_t = torch.cat([x[..., :IN_JOINTS.start], read, x[..., IN_JOINTS.stop:IN_STATE.start], state], -1)
        y, h = forward(w_in, w_out, x_t)
        outs.append(y)
        hids.append(h)
        state = y[..., layout.out_joints]
        if classic:
            state = state.detach()
        joints = state if closed_loop else joint_rows[:, t + 1].expand(S, N, J)
    return torch.stack(outs), torch.stack(hids)


def check_shapes(w_in, w_out, layout=None):
    (layout or default_layout()).check_weights(w_in.shape, w_out.shape)


class JordanNet(torch.nn.Module):
    """One seed's weights as a module: `step` from the five input groups, `rollout` over time.
    layout: the lexicon's data.Layout (default: the default lexicon's)."""

    def __init__(self, w_in, w_out, layout=None):
        super().__init__()
        self.layout = layout or default_layout()
        check_shapes(w_in, w_out, self.layout)
        self.w_in = torch.nn.Parameter(w_in.clone())
        self.w_out = torch.nn.Parameter(w_out.clone())

    @property
    def hidden_size(self):
        return self.w_in.shape[1]

    def forward(self, x):
        return forward(self.w_in, self.w_out, x)

    def step(self, action_word, joints, object_word, features, state):
        """One time step from its five input groups (layout.inputs, joints normalised). The next
        state is outputs[layout.out_joints], the motor output."""
        as_t = lambda v: torch.as_tensor(v, dtype=self.w_in.dtype)
        lay = self.layout
        x = torch.zeros(*as_t(joints).shape[:-1], lay.n_in, dtype=self.w_in.dtype)
        x[..., lay.in_action], x[..., lay.in_joints], x[..., lay.in_object] = \
            as_t(action_word), as_t(joints), as_t(object_word)
        x[..., lay.in_features], x[..., lay.in_state] = as_t(features), as_t(state)
        with torch.no_grad():
            return self(x)

    def rollout(self, action_word, object_word, features, joints0):
        """Closed loop from joints0 (its own motor output becomes the next proprioception).
        Returns (outputs, hidden) stacked over time: (12, n_out), (12, H)."""
        as_t = lambda v: torch.as_tensor(v, dtype=self.w_in.dtype)
        lay = self.layout
        static = torch.zeros(1, lay.n_in + 1, dtype=self.w_in.dtype)
        static[0, lay.in_action], static[0, lay.in_object], static[0, lay.in_features] = \
            as_t(action_word), as_t(object_word), as_t(features)
        static[0, lay.n_in] = 1.0
        with torch.no_grad():
            y, h = rollout(self.w_in[None], self.w_out[None], static,
                           as_t(joints0).expand(1, STEPS + 1, lay.n_joint), closed_loop=True, layout=lay)
        return y[:, 0, 0], h[:, 0, 0]
