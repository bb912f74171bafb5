"""The trained network driving the robot, one command at a time. Pure: no rclpy.

Each step takes the arm joints measured on the robot (normalised with the checkpoint's
limits, Eq. 4), the words and the features latched when the command was accepted, and the
state units (the previous motor output, 0.5 at the start); its motor output, de-normalised
(Eq. 5), is the next set-point. The executed trajectory is the measured joints at every
step, compared by DTW with the trained ones when the command is done.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from grounding_lab import checkpoint, dtw
from grounding_lab.data import OUT_SLICES, STEPS
from .verbal_command import VerbalCommand

GRIP_FOR_SIZE = {True: 'power', False: 'precision'}  # paper Sect. 4.2.2: big tools, power grasp


def _logistic(x):
    return 1.0 / (1.0 + np.exp(-x))


def one_hot(words, word: str | None) -> np.ndarray:
    vector = np.zeros(len(words))
    if word is not None:
        vector[list(words).index(word)] = 1.0
    return vector


@dataclass
class Execution:
    """One accepted command on its way through the network's time steps."""
    command: VerbalCommand
    features: np.ndarray
    steps: int = STEPS
    step: int = 0
    state: np.ndarray | None = None
    measured: list = field(default_factory=list)
    setpoints: list = field(default_factory=list)
    outputs: list = field(default_factory=list)

    @property
    def finished_stepping(self) -> bool:
        return self.step >= self.steps

    @property
    def grip(self) -> str:
        return GRIP_FOR_SIZE[bool(self.features[0] >= 0.5)]


class LiveNetwork:
    def __init__(self, net, lower, upper, action_words, object_words, references: dict, home):
        self.net = net
        # The same weights as numpy arrays: a live step is two small products, and torch's
        # per-call overhead would be most of its time.
        self.w_in = net.w_in.detach().numpy().astype(float)     # input layer, bias row last
        self.w_out = net.w_out.detach().numpy().astype(float)   # hidden to output, bias row last
        self.home = np.asarray(home, dtype=float)
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.action_words = tuple(action_words)
        self.object_words = tuple(object_words)
        self.references = {name: np.asarray(q, dtype=float) for name, q in references.items()}

    @classmethod
    def from_files(cls, checkpoint_path, dataset: dict, seed='best') -> 'LiveNetwork':
        """CheckpointError if the checkpoint is missing, corrupt or from another lexicon."""
        net, _config, _lexicon, norm = checkpoint.load(checkpoint_path, seed=seed, lexicon=dataset['lexicon'])
        references = {s['action']: s['joints_rad'] for s in dataset['sequences'] if s['stage'] == 2}
        # Every recorded action starts and ends here; the robot goes back to it after a command.
        home = np.mean([q[0] for q in references.values()], axis=0)
        return cls(net, norm['lower'], norm['upper'], dataset['action_words'], dataset['object_words'],
                   references, home)

    # --- Eq. 4 and 5 ----------------------------------------------------------------------
    def normalise(self, joints_rad) -> np.ndarray:
        return (np.asarray(joints_rad, dtype=float) - self.lower) / (self.upper - self.lower)

    def denormalise(self, joints_norm) -> np.ndarray:
        return self.lower + np.asarray(joints_norm, dtype=float) * (self.upper - self.lower)

    # --- stepping ------------------------------------------------------------------------
    def start(self, command: VerbalCommand, features) -> Execution:
        return Execution(command, np.asarray(features, dtype=float).copy(), state=np.full(7, 0.5))

    def advance(self, execution: Execution, measured_rad) -> np.ndarray:
        """Record the measured joints, run one network step, return the next set-point (rad)."""
        execution.measured.append(np.asarray(measured_rad, dtype=float).copy())
        inputs = np.concatenate([
            one_hot(self.action_words, execution.command.action_word), self.normalise(measured_rad),
            one_hot(self.object_words, execution.command.object_word), execution.features,
            execution.state, [1.0]])
        outputs = _logistic(_logistic(inputs @ self.w_in) @ self.w_out[:-1] + self.w_out[-1])
        motor = outputs[OUT_SLICES['joints']]
        execution.state = motor.copy()
        execution.outputs.append(outputs)
        execution.step += 1
        setpoint = self.denormalise(motor)
        execution.setpoints.append(setpoint)
        return setpoint

    def finish(self, execution: Execution, final_measured_rad) -> dict:
        """The summary of a finished command: words out, executed trajectory, nearest action."""
        execution.measured.append(np.asarray(final_measured_rad, dtype=float).copy())
        executed = np.array(execution.measured)
        distances = {name: dtw.distance(executed, q) for name, q in self.references.items()}
        nearest = min(distances, key=distances.get)
        mean_out = np.mean(execution.outputs, axis=0)
        words_out = (self.action_words[int(np.argmax(mean_out[OUT_SLICES['action']]))],
                     self.object_words[int(np.argmax(mean_out[OUT_SLICES['object']]))])
        return {
            'nearest_action': nearest,
            'dtw_to_nearest': round(distances[nearest], 4),
            'dtw': {name: round(d, 4) for name, d in sorted(distances.items(), key=lambda kv: kv[1])},
            'words_out': ' '.join(words_out),
            'trajectory': {
                'rows': len(executed),
                'start_rad': np.round(executed[0], 4).tolist(),
                'end_rad': np.round(executed[-1], 4).tolist(),
                'min_rad': np.round(executed.min(axis=0), 4).tolist(),
                'max_rad': np.round(executed.max(axis=0), 4).tolist(),
            },
            'executed_rad': np.round(executed, 5).tolist(),
        }
