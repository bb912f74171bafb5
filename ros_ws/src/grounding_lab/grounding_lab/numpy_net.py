"""One step of the Jordan P-RNN in numpy, from weights exported beside the checkpoint.

The live node drives the robot with this, importing no torch: a step is two small
products, and torch's import time and per-call overhead would be most of its cost.
`checkpoint.export_weights` writes the file (models/default.npz beside models/default.pt);
tests/grounding_lab/test_numpy_net.py proves `step` equals model.py's torch forward.
"""
from __future__ import annotations

import hashlib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .data import Layout

FORMAT = "grounding-net-weights"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint or its exported weights are missing, unreadable, of another kind, or made
    for another lexicon."""


def logistic(x):
    return 1.0 / (1.0 + np.exp(-x))


def step(w_in, w_out, x):
    """x (..., n_in) -> (outputs (..., n_out), hidden (..., H)): logistic units, bias rows last.
    The same sum as model.forward."""
    hidden = logistic(x @ w_in[:-1] + w_in[-1])
    return logistic(hidden @ w_out[:-1] + w_out[-1]), hidden


@dataclass(frozen=True)
class ExportedNet:
    """One seed's weights and what the live node needs to use them."""
    w_in: np.ndarray            # (n_in + 1, H) input + bias -> hidden
    w_out: np.ndarray           # (H + 1, n_out) hidden + bias -> outputs
    lower: np.ndarray           # (J,) Eq. 4/5 limits, radians
    upper: np.ndarray
    action_words: tuple
    object_words: tuple
    lexicon_sha256: str
    seed: int
    stage: int

    def step(self, x):
        return step(self.w_in, self.w_out, x)

    @property
    def layout(self) -> Layout:
        """The layout of the lexicon it was trained on: its words, its joints, and the feature
        width that the input rows leave (the export stores no separate number for it)."""
        n_joint, n_action, n_object = len(self.lower), len(self.action_words), len(self.object_words)
        n_feature = self.w_in.shape[0] - 1 - n_action - n_object - 2 * n_joint
        return Layout(self.action_words, self.object_words, n_feature, n_joint)


def weights_path(checkpoint_path) -> Path:
    """Where the exported weights of a checkpoint lie: same name, .npz."""
    return Path(checkpoint_path).with_suffix(".npz")


# Hex digits of a model's id: as many as git's short commit names, unique among the models one
# machine holds.
MODEL_ID_DIGITS = 12


def model_id(checkpoint_path) -> str:
    """A short name of the weights the node runs, for its statuses: the sha256 prefix of the
    exported .npz (the node reads that file, not the .pt)."""
    digest = hashlib.sha256(weights_path(checkpoint_path).read_bytes()).hexdigest()
    return digest[:MODEL_ID_DIGITS]


def save(path, w_in, w_out, seeds, best_seed, stage, lower, upper, action_words, object_words, lexicon_sha256):
    """Every seed's weights after one stage: w_in (S, n_in+1, H), w_out (S, H+1, n_out)."""
    np.savez(path, format=FORMAT, version=VERSION, w_in=w_in, w_out=w_out, seeds=np.asarray(seeds, int),
             best_seed=int(best_seed), stage=int(stage), lower=lower, upper=upper,
             action_words=np.array(action_words), object_words=np.array(object_words),
             lexicon_sha256=lexicon_sha256)


@dataclass
class ExportedModel:
    """One seed of any model family (grounding_lab.models) and what the live node needs: the same
    fields and `step(x) -> (outputs, hidden)` as ExportedNet. A model that keeps something from
    step to step within a command (model_steps' carry) starts a new command when `reset()` is
    called or when the state units read 0.5, the value every command starts with."""
    model: str
    model_config: dict
    params: dict
    lower: np.ndarray
    upper: np.ndarray
    action_words: tuple
    object_words: tuple
    lexicon_sha256: str
    seed: int
    stage: int
    n_feature: int
    _carry: object = None

    def reset(self):
        self._carry = None

    def step(self, x):
        from . import model_steps
        x = np.asarray(x, float)
        if np.all(x[self.layout.in_state] == 0.5):
            self._carry = None
        y, h, self._carry = model_steps.STEPS[self.model](self.params, x, self._carry)
        return y, h

    @property
    def layout(self) -> Layout:
        return Layout(self.action_words, self.object_words, self.n_feature, len(self.lower))


MODEL_FORMAT = "grounding-model-weights"


def save_model(path, model, model_config, params, seeds, best_seed, stage, lower, upper, action_words, object_words,
               lexicon_sha256, n_feature):
    """Every seed's parameters of a non-Jordan model after one stage: params {name: (S, ...)}."""
    import json
    np.savez(path, format=MODEL_FORMAT, version=VERSION, model=model, model_config=json.dumps(model_config),
             param_names=np.array(sorted(params)), **{f"p_{k}": v for k, v in params.items()},
             seeds=np.asarray(seeds, int), best_seed=int(best_seed), stage=int(stage), lower=lower, upper=upper,
             action_words=np.array(action_words), object_words=np.array(object_words),
             lexicon_sha256=lexicon_sha256, n_feature=int(n_feature))


def _load_model(f, npz, seed):
    import json
    seeds = f["seeds"].tolist()
    seed = int(f["best_seed"]) if seed == "best" else seed
    if seed not in seeds:
        raise CheckpointError(f"{npz} holds seeds {seeds[0]}..{seeds[-1]}, not {seed}")
    k = seeds.index(seed)
    params = {n: f[f"p_{n}"][k].astype(float) for n in f["param_names"].tolist()}
    return ExportedModel(str(f["model"]), json.loads(str(f["model_config"])), params, f["lower"].astype(float),
                         f["upper"].astype(float), tuple(f["action_words"].tolist()),
                         tuple(f["object_words"].tolist()), str(f["lexicon_sha256"]), int(seed), int(f["stage"]),
                         int(f["n_feature"]))


def load(path, seed="best", lexicon_sha256=None) -> ExportedNet:
    """One seed from the exported weights of a checkpoint (a path ending .pt: the .npz beside
    it) or an .npz. lexicon_sha256: if given, the weights must be for that lexicon."""
    path = Path(path)
    npz = weights_path(path)
    if not npz.is_file():
        if not path.is_file():
            raise CheckpointError(f"checkpoint {path} does not exist")
        if path.suffix != ".npz" and not zipfile.is_zipfile(path):
            raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file")
        raise CheckpointError(f"checkpoint {path} has no exported weights {npz}; write them with "
                              f"python -m grounding_lab.checkpoint export {path}")
    try:
        # our own handle: np.load leaks the one it opens when the file is no zip (half-written)
        with open(npz, "rb") as handle, np.load(handle, allow_pickle=False) as f:
            if str(f["format"]) == MODEL_FORMAT and int(f["version"]) == VERSION:
                net = _load_model(f, npz, seed)
                if lexicon_sha256 is not None and net.lexicon_sha256 != lexicon_sha256:
                    raise CheckpointError(f"checkpoint {path} was trained on another lexicon (sha256 "
                                          f"{net.lexicon_sha256[:12]}... != {lexicon_sha256[:12]}...); retrain it "
                                          "on this lexicon's dataset")
                return net
            if str(f["format"]) != FORMAT:
                raise CheckpointError(f"{npz} is not a {FORMAT} file")
            if int(f["version"]) != VERSION:
                raise CheckpointError(f"{npz} has version {int(f['version'])}, this code reads {VERSION}")
            seeds = f["seeds"].tolist()
            seed = int(f["best_seed"]) if seed == "best" else seed
            if seed not in seeds:
                raise CheckpointError(f"{npz} holds seeds {seeds[0]}..{seeds[-1]}, not {seed}")
            k = seeds.index(seed)
            net = ExportedNet(f["w_in"][k].astype(float), f["w_out"][k].astype(float), f["lower"].astype(float),
                              f["upper"].astype(float), tuple(f["action_words"].tolist()),
                              tuple(f["object_words"].tolist()), str(f["lexicon_sha256"]), int(seed),
                              int(f["stage"]))
    except (OSError, ValueError, KeyError, IndexError, zipfile.BadZipFile) as e:
        raise CheckpointError(f"{npz} is corrupt or not an exported-weights file: {type(e).__name__}: {e}") from e
    lay = net.layout
    if lay.n_feature <= 0 or net.w_out.shape != (net.w_in.shape[1] + 1, lay.n_out):
        raise CheckpointError(f"{npz}: weight shapes {net.w_in.shape}, {net.w_out.shape} do not fit a Jordan net "
                              f"of its {lay.n_action} action words, {lay.n_object} object words and "
                              f"{lay.n_joint} joints")
    if lexicon_sha256 is not None and net.lexicon_sha256 != lexicon_sha256:
        raise CheckpointError(f"checkpoint {path} was trained on another lexicon (sha256 "
                              f"{net.lexicon_sha256[:12]}... != {lexicon_sha256[:12]}...); retrain it on this "
                              "lexicon's dataset")
    return net
