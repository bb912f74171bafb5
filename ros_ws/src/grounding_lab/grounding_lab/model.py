"""One seed's Jordan P-RNN (Sect. 4.2.1) as a stepping function, for the live node and tests.

Training runs all seeds at once in bptt.py on the same weight layout; this module is the
plain, readable statement of what one step computes.
"""
import torch

from .data import IN_ACTION, IN_FEATURES, IN_JOINTS, IN_OBJECT, IN_STATE, N_IN, OUT_JOINTS, STEPS


class JordanNet(torch.nn.Module):
    def __init__(self, w_in, w_out):
        super().__init__()
        if w_in.shape[0] != N_IN + 1 or w_out.shape[1] != 49 or w_out.shape[0] != w_in.shape[1] + 1:
            raise ValueError(f"weight shapes {tuple(w_in.shape)}, {tuple(w_out.shape)} do not fit the "
                             f"{N_IN}-input, 49-output Jordan net")
        self.w_in = torch.nn.Parameter(w_in.clone())
        self.w_out = torch.nn.Parameter(w_out.clone())

    @property
    def hidden_size(self):
        return self.w_in.shape[1]

    def initial_state(self, batch=()):
        return torch.full((*batch, 7), 0.5, dtype=self.w_in.dtype)

    def forward(self, x):
        """x (..., 56) -> (outputs (..., 49), hidden (..., H)); logistic units, bias rows last."""
        hidden = torch.sigmoid(x @ self.w_in[:N_IN] + self.w_in[N_IN])
        outputs = torch.sigmoid(hidden @ self.w_out[:-1] + self.w_out[-1])
        return outputs, hidden

    def step(self, action_word, joints, object_word, features, state):
        """One time step from its five input groups (14, 7, 12, 16, 7 values, joints
        normalised). The next state is outputs[26:33], the motor output."""
        as_t = lambda v: torch.as_tensor(v, dtype=self.w_in.dtype)
        x = torch.zeros(*as_t(joints).shape[:-1], N_IN, dtype=self.w_in.dtype)
        x[..., IN_ACTION], x[..., IN_JOINTS], x[..., IN_OBJECT] = as_t(action_word), as_t(joints), as_t(object_word)
        x[..., IN_FEATURES], x[..., IN_STATE] = as_t(features), as_t(state)
        with torch.no_grad():
            return self(x)

    def rollout(self, action_word, object_word, features, joints0, steps=STEPS, joint_rows=None):
        """Closed loop from joints0 (its own motor output becomes the next proprioception),
        or teacher forced when joint_rows (steps, 7) is given. Returns (outputs, hidden)
        stacked over time: (steps, 49), (steps, H)."""
        state, joints = self.initial_state(), torch.as_tensor(joints0, dtype=self.w_in.dtype)
        outs, hids = [], []
        for t in range(steps):
            if joint_rows is not None:
                joints = torch.as_tensor(joint_rows[t], dtype=self.w_in.dtype)
            y, h = self.step(action_word, joints, object_word, features, state)
            outs.append(y)
            hids.append(h)
            state = joints = y[OUT_JOINTS]
        return torch.stack(outs), torch.stack(hids)
