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

from grounding_lab import dtw, numpy_net
from grounding_lab.data import STEPS, normalisation_range, one_hot
from grounding_lab.numpy_net import (  # noqa: F401  (statuses name the model)
    MODEL_ID_DIGITS,
    CheckpointError,  # noqa: F401  (the node reports it)
    model_id,
)
from icub_sim.features import SIZE_INDEX

from .verbal_command import VerbalCommand

GRIP_FOR_SIZE = {True: 'power', False: 'precision'}  # paper Sect. 4.2.2: big tools, power grasp


@dataclass
class Execution:
    """One accepted command on its way through the network's time steps."""
    command: VerbalCommand
    features: np.ndarray
    text: str = ''               # the command as the user sent it (bounded), for its statuses
    steps: int = STEPS
    step: int = 0
    state: np.ndarray | None = None
    measured: list = field(default_factory=list)
    measured_stamps_ns: list = field(default_factory=list)  # the joint state each row was read from
    setpoints: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    # The network it started on: it finishes on it even if the node swaps models meanwhile.
    network: LiveNetwork | None = None

    @property
    def finished_stepping(self) -> bool:
        return self.step >= self.steps

    @property
    def grip(self) -> str:
        return GRIP_FOR_SIZE[bool(self.features[SIZE_INDEX] >= 0.5)]




class LiveNetwork:
    def __init__(self, net: numpy_net.ExportedNet, action_words, object_words, references: dict, home,
                 model: str = ''):
        self.model = model    # model_id of its weights, named in every status of its commands
        self.net = net        # the checkpoint's exported weights, stepped in numpy (no torch)
        self.home = np.asarray(home, dtype=float)
        self.range = normalisation_range(net.lower, net.upper)   # Eq. 4/5, the checkpoint's limits
        self.action_words = tuple(action_words)
        self.object_words = tuple(object_words)
        self.references = {name: np.asarray(q, dtype=float) for name, q in references.items()}
        self.outputs = net.layout.outputs     # the slices of its lexicon's layout (grounding_lab.data.Layout)

    @classmethod
    def from_files(cls, checkpoint_path, dataset: dict, seed='best') -> 'LiveNetwork':
        """CheckpointError if the checkpoint or its exported weights (the .npz beside it,
        grounding_lab.numpy_net) are missing, corrupt or from another lexicon. The export
        holds every seed after stage III; `seed` is 'best' or a seed number."""
        net = numpy_net.load(checkpoint_path, seed, lexicon_sha256=dataset['lexicon_sha256'])
        return cls.for_dataset(net, dataset, model_id(checkpoint_path))

    @classmethod
    def for_dataset(cls, net: numpy_net.ExportedNet, dataset: dict, model: str = '') -> 'LiveNetwork':
        """Loaded weights with the data set of their lexicon (words, trained trajectories)."""
        references = {s['action']: s['joints_rad'] for s in dataset['sequences'] if s['stage'] == 2}
        # Every recorded action starts and ends here; the robot goes back to it after a command.
        home = np.mean([q[0] for q in references.values()], axis=0)
        return cls(net, dataset['action_words'], dataset['object_words'], references, home, model)

    # --- Eq. 4 and 5 ----------------------------------------------------------------------
    def normalise(self, joints_rad) -> np.ndarray:
        return self.range.normalise(joints_rad)

    def denormalise(self, joints_norm) -> np.ndarray:
        return self.range.denormalise(joints_norm)

    # --- stepping ------------------------------------------------------------------------
    @property
    def feature_count(self) -> int:
        return self.net.layout.n_feature

    def start(self, command: VerbalCommand, features, text: str = '') -> Execution:
        return Execution(command, np.asarray(features, dtype=float).copy(), text,
                         state=np.full(self.net.layout.n_joint, 0.5), network=self)

    def advance(self, execution: Execution, measured_rad) -> np.ndarray:
        """Record the measured joints, run one network step, return the next set-point (rad)."""
        execution.measured.append(np.asarray(measured_rad, dtype=float).copy())
        inputs = np.concatenate([
            one_hot(self.action_words, execution.command.action_word), self.normalise(measured_rad),
            one_hot(self.object_words, execution.command.object_word), execution.features,
            execution.state])
        outputs, _hidden = self.net.step(inputs)
        motor = outputs[self.outputs['joints']]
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
        words_out = (self.action_words[int(np.argmax(mean_out[self.outputs['action']]))],
                     self.object_words[int(np.argmax(mean_out[self.outputs['object']]))])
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
