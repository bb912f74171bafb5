"""Read dataset_v1.json (docs/dataset.md): the network's layout, the checks, the encodings.

Torch-free, so the live node can use it; patterns.py turns sequences into training tensors.

The layout (paper Sect. 4.2.1) is derived from the dataset's words, never written down:
  input  = action words A | joints J | object words O | features F | state J  (+ bias)
  output = action words A | object words O | joints J | features F
with A = the lexicon's actions + abstract words, O = its tools, F = the feature encoding's
width (icub_sim.features) and J = the arm joints recorded (the paper's 14, 7, 12, 16, 7).
`Layout.of(dataset)` is the one place these widths and slices are computed.
"""
import functools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from icub_sim.normalisation import NormalisationRange

STEPS = 12                     # network time steps per sequence (the dataset contract's `steps`)


@dataclass(frozen=True)
class Layout:
    """Widths and slices of the Jordan net's input and output for one lexicon."""
    action_words: tuple
    object_words: tuple
    n_feature: int
    n_joint: int

    @classmethod
    def of(cls, dataset):
        """The layout of a dataset (or a checkpoint/export holding the same fields)."""
        features = dataset["features"]
        n_feature = len(next(iter(features.values()))) if features else 0
        return cls(tuple(dataset["action_words"]), tuple(dataset["object_words"]), n_feature,
                   len(dataset["joint_names"]) if "joint_names" in dataset else len(dataset["normalisation"]["lower"]))

    @classmethod
    def of_lexicon(cls, lexicon, n_joint):
        """The layout a dataset made from this icub_sim Lexicon will have."""
        from icub_sim.features import FEATURE_COUNT
        return cls(tuple(lexicon.action_words), tuple(lexicon.object_words), FEATURE_COUNT, n_joint)

    @property
    def n_action(self):
        return len(self.action_words)

    @property
    def n_object(self):
        return len(self.object_words)

    def _cuts(self, widths):
        ends = np.cumsum(widths)
        return [slice(int(e - w), int(e)) for e, w in zip(ends, widths)]

    @property
    def inputs(self):
        """Input group -> slice, in the input's order."""
        names = ("action", "joints", "object", "features", "state")
        return dict(zip(names, self._cuts((self.n_action, self.n_joint, self.n_object, self.n_feature,
                                           self.n_joint))))

    @property
    def outputs(self):
        """Output group -> slice, in the output's order (config.OUTPUT_GROUPS)."""
        names = ("action", "object", "joints", "features")
        return dict(zip(names, self._cuts((self.n_action, self.n_object, self.n_joint, self.n_feature))))

    in_action = property(lambda self: self.inputs["action"])
    in_joints = property(lambda self: self.inputs["joints"])
    in_object = property(lambda self: self.inputs["object"])
    in_features = property(lambda self: self.inputs["features"])
    in_state = property(lambda self: self.inputs["state"])
    out_joints = property(lambda self: self.outputs["joints"])
    n_in = property(lambda self: self.in_state.stop)           # the bias is one more input row, always 1
    n_out = property(lambda self: self.outputs["features"].stop)

    def check_weights(self, w_in_shape, w_out_shape):
        """ValueError unless (.., n_in + 1, H) and (.., H + 1, n_out) fit this layout."""
        if w_in_shape[-2] != self.n_in + 1 or w_out_shape[-1] != self.n_out or w_out_shape[-2] != w_in_shape[-1] + 1:
            raise ValueError(f"weight shapes {tuple(w_in_shape)}, {tuple(w_out_shape)} do not fit the "
                             f"{self.n_in}-input, {self.n_out}-output Jordan net of this lexicon")


@functools.lru_cache(maxsize=1)
def default_layout():
    """The layout of the default lexicon (data/lexicon.json or $ICUB_LEXICON): for code and
    tests that build a network without a dataset at hand."""
    from icub_sim.lexicon import load_lexicon
    from icub_sim.robot import ARM_JOINTS
    return Layout.of_lexicon(load_lexicon(), len(ARM_JOINTS))


_DEFAULT_NAMES = {"N_ACTION": "n_action", "N_OBJECT": "n_object", "N_FEATURE": "n_feature", "N_JOINT": "n_joint",
                  "IN_ACTION": "in_action", "IN_JOINTS": "in_joints", "IN_OBJECT": "in_object",
                  "IN_FEATURES": "in_features", "IN_STATE": "in_state", "N_IN": "n_in", "N_OUT": "n_out",
                  "OUT_SLICES": "outputs", "OUT_JOINTS": "out_joints"}


class DatasetError(ValueError):
    """The dataset file is missing, unreadable or breaks the docs/dataset.md contract."""


def load_dataset(path):
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"dataset file {path} does not exist (make it with scripts/make_dataset.sh)")
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DatasetError(f"dataset file {path} is not valid JSON: {e}") from e
    if not isinstance(d, dict) or d.get("format") != "icub-grounding-dataset":
        raise DatasetError(f"{path}: 'format' is not 'icub-grounding-dataset'")
    if d.get("version") != 1:
        raise DatasetError(f"{path}: version {d.get('version')!r}, this code reads version 1")
    for key in ("lexicon", "normalisation", "action_words", "object_words", "features", "sequences"):
        if key not in d:
            raise DatasetError(f"{path}: missing field {key!r}")
    if d.get("steps") != STEPS:
        raise DatasetError(f"{path}: steps = {d.get('steps')!r}, the network is sized for {STEPS}")
    check_words(d, path)
    n_joint = Layout.of(d).n_joint
    for i, s in enumerate(d["sequences"]):
        q = np.asarray(s.get("joints_rad"), dtype=float)
        if q.shape != (STEPS + 1, n_joint):
            raise DatasetError(f"{path}: sequence {i} joints_rad has shape {q.shape}, expected {(STEPS + 1, n_joint)}")
        if s.get("stage") not in (1, 2, 3):
            raise DatasetError(f"{path}: sequence {i} has stage {s.get('stage')!r}")
    return d


def check_words(d, path):
    """The word lists must be the lexicon's (docs/dataset.md): actions then abstract words, tools."""
    lex = d["lexicon"]
    try:
        actions = [a["name"] for a in lex["actions"]] + list(lex["abstract_words"])
        tools = [t["name"] for t in lex["tools"]]
    except (KeyError, TypeError) as e:
        raise DatasetError(f"{path}: its lexicon lacks {e}") from e
    if list(d["action_words"]) != actions or list(d["object_words"]) != tools:
        raise DatasetError(f"{path}: action_words/object_words are not its lexicon's actions + abstract words "
                           f"({len(actions)}) and tools ({len(tools)})")
    widths = {len(v) for v in d["features"].values()}
    if set(d["features"]) != set(tools) or len(widths) != 1:
        raise DatasetError(f"{path}: 'features' needs one vector of one width per tool")


def normalisation_limits(dataset, config):
    """(lower, upper) radians for Eq. 4/5 under config.normalisation."""
    if config.normalisation == "urdf":
        n = dataset["normalisation"]
        return np.asarray(n["lower"], float), np.asarray(n["upper"], float)
    q = np.concatenate([np.asarray(s["joints_rad"], float) for s in dataset["sequences"]])
    lo, hi = q.min(0), q.max(0)
    centre, span = (lo + hi) / 2, np.maximum(hi - lo, config.norm_min_range)
    half = span * (0.5 + config.norm_margin)
    return centre - half, centre + half


def normalisation_range(lower, upper, preset="limits"):
    """Eq. 4/5 for these limits; icub_sim.normalisation holds the one implementation."""
    return NormalisationRange(preset, tuple(map(float, lower)), tuple(map(float, upper)))


def normalise(q_rad, lower, upper):
    return normalisation_range(lower, upper).normalise(q_rad)


def denormalise(q_norm, lower, upper):
    return normalisation_range(lower, upper).denormalise(q_norm)


def one_hot(words, word):
    v = np.zeros(len(words))
    if word is not None:
        if word not in words:
            raise DatasetError(f"word {word!r} is not in the lexicon {words}")
        v[words.index(word)] = 1.0
    return v


def input_vector(dataset, action_word, object_word, tool, layout=None):
    """The static part of the input (words + features, bias = 1; joints and state are 0)."""
    layout = layout or Layout.of(dataset)
    x = np.zeros(layout.n_in + 1)
    x[layout.in_action] = one_hot(dataset["action_words"], action_word)
    x[layout.in_object] = one_hot(dataset["object_words"], object_word)
    x[layout.in_features] = dataset["features"][tool]
    x[layout.n_in] = 1.0
    return x


def action_word_target(dataset, seq, config):
    words = dataset["action_words"]
    if seq["stage"] == 1:
        return np.zeros(len(words))
    if seq["stage"] == 2 or config.abstract_word_target == "input":
        return one_hot(words, seq["action_word"])
    basic = one_hot(words, seq["action"])
    return basic if config.abstract_word_target == "basic" else basic + one_hot(words, seq["action_word"])


def command_name(seq):
    if seq["action_word"] is None and seq["object_word"] is None:
        return f"(silent) sees {seq['tool']}"
    return f"{seq['action_word'] or '-'} {seq['object_word'] or '-'}"


def stage_sequences(dataset, stages):
    return [s for s in dataset["sequences"] if s["stage"] in stages]


def __getattr__(name):
    # Patterns and build_patterns moved to patterns.py (they need torch); old imports still work.
    if name in ("Patterns", "build_patterns"):
        from . import patterns
        return getattr(patterns, name)
    # The old module-level sizes, now the default lexicon's layout (code that has a dataset
    # uses Layout.of(dataset)).
    if name in _DEFAULT_NAMES:
        return getattr(default_layout(), _DEFAULT_NAMES[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
