"""Read dataset_v1.json (docs/dataset.md): the network's layout, the checks, the encodings.

Torch-free, so the live node can use it; patterns.py turns sequences into training tensors.

Layouts (fixed by the paper, Sect. 4.2.1):
  input  = action word 14 | joints 7 | object word 12 | features 16 | state 7  (+ bias)
  output = action word 14 | object word 12 | joints 7 | features 16
"""
import json
from pathlib import Path

import numpy as np
from icub_sim.normalisation import NormalisationRange

N_ACTION, N_JOINT, N_OBJECT, N_FEATURE = 14, 7, 12, 16
IN_ACTION = slice(0, 14)
IN_JOINTS = slice(14, 21)
IN_OBJECT = slice(21, 33)
IN_FEATURES = slice(33, 49)
IN_STATE = slice(49, 56)
N_IN = 56                      # the bias is one more input row, always 1
OUT_SLICES = {"action": slice(0, 14), "object": slice(14, 26),
              "joints": slice(26, 33), "features": slice(33, 49)}
OUT_JOINTS = OUT_SLICES["joints"]
N_OUT = 49
STEPS = 12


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
    if len(d["action_words"]) != N_ACTION or len(d["object_words"]) != N_OBJECT:
        raise DatasetError(f"{path}: need {N_ACTION} action words and {N_OBJECT} object words")
    for i, s in enumerate(d["sequences"]):
        q = np.asarray(s.get("joints_rad"), dtype=float)
        if q.shape != (STEPS + 1, N_JOINT):
            raise DatasetError(f"{path}: sequence {i} joints_rad has shape {q.shape}, expected (13, 7)")
        if s.get("stage") not in (1, 2, 3):
            raise DatasetError(f"{path}: sequence {i} has stage {s.get('stage')!r}")
    return d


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


def input_vector(dataset, action_word, object_word, tool):
    """The static part of the input (words + features, bias = 1; joints and state are 0)."""
    x = np.zeros(N_IN + 1)
    x[IN_ACTION] = one_hot(dataset["action_words"], action_word)
    x[IN_OBJECT] = one_hot(dataset["object_words"], object_word)
    x[IN_FEATURES] = dataset["features"][tool]
    x[N_IN] = 1.0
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
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
