"""The stage I of Sect. 5.1 as a data option: actions with the vision silent, objects with
the arm still, derived from the committed file without changing it."""
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from grounding_lab import stage_one
from grounding_lab.config import get_preset
from grounding_lab.data import IN_ACTION, IN_FEATURES, IN_OBJECT, OUT_SLICES, load_dataset, normalisation_limits

DATA = Path(__file__).resolve().parents[2] / "data" / "dataset_v1.json"
pytestmark = pytest.mark.skipif(not DATA.is_file(), reason="data/dataset_v1.json not made yet")


@pytest.fixture(scope="module")
def dataset():
    return load_dataset(DATA)


@pytest.fixture(scope="module")
def split(dataset):
    config = get_preset("paper", dtype="float64")
    lower, upper = normalisation_limits(dataset, config)
    return stage_one.split_sequences(dataset), stage_one.split_patterns(dataset, config, lower, upper)


def test_shapes(dataset, split):
    seqs, pats = split
    n = len(dataset["lexicon"]["actions"])
    assert [s["kind"] for s in seqs] == ["action"] * n + ["object"] * n
    assert pats.static.shape == (2 * n, 57) and pats.joints.shape == (2 * n, 13, 7)
    assert pats.targets.shape == (2 * n, 49) and pats.mask.shape == (2 * n, 49)
    assert all(np.asarray(s["joints_rad"]).shape == (13, 7) for s in seqs)


def test_silent_inputs_and_errors(dataset, split):
    seqs, pats = split
    n = len(seqs) // 2
    assert torch.all(pats.static[:, IN_ACTION] == 0) and torch.all(pats.static[:, IN_OBJECT] == 0)  # language silent
    assert torch.all(pats.static[:n, IN_FEATURES] == 0)                                          # vision silent
    for k in range(n, 2 * n):                                                                    # objects: seen ...
        assert pats.static[k, IN_FEATURES].tolist() == dataset["features"][seqs[k]["tool"]]
        assert torch.allclose(pats.joints[k], pats.joints[k, :1].expand(13, 7))                   # ... arm still
    firsts = [s for s in dataset["sequences"] if s["stage"] == 1]
    for k, s in enumerate(firsts):  # actions: recorded joints
        assert seqs[k]["joints_rad"] == s["joints_rad"]
        assert seqs[n + k]["joints_rad"][5] == s["joints_rad"][0]                                # home row
    joints, features = OUT_SLICES["joints"], OUT_SLICES["features"]
    assert torch.all(pats.mask[:, joints] == 1)
    assert torch.all(pats.mask[:n, features] == 0) and torch.all(pats.mask[n:, features] == 1)
    assert torch.all(pats.mask[:, OUT_SLICES["action"]] == 0) and torch.all(pats.mask[:, OUT_SLICES["object"]] == 0)


def test_split_stage_one_is_teacher_forced_and_paired_is_the_file(dataset):
    config = get_preset("default", stage_one="split")
    lower, upper = normalisation_limits(dataset, config)
    pats, cfg = stage_one.stage_patterns(dataset, config, 1, lower, upper)
    assert config.closed_loop_training and not cfg.closed_loop_training and pats.static.shape[0] == 24
    _, cfg2 = stage_one.stage_patterns(dataset, config, 2, lower, upper)
    assert cfg2.closed_loop_training
    paired, _ = stage_one.stage_patterns(dataset, get_preset("default", stage_one="paired"), 1, lower, upper)
    assert paired.static.shape[0] == 12 and torch.all(paired.static[:, IN_FEATURES].sum(1) > 0)
    with pytest.raises(ValueError, match="stage_one"):
        get_preset("default", stage_one="halved")


def test_regeneration_is_byte_identical_and_leaves_the_file_alone(dataset):
    digest = hashlib.sha256(DATA.read_bytes()).hexdigest()
    first = json.dumps(stage_one.split_sequences(dataset))
    second = json.dumps(stage_one.split_sequences(load_dataset(DATA)))
    assert first == second
    assert hashlib.sha256(DATA.read_bytes()).hexdigest() == digest
    # the committed file regenerates byte for byte: tests/dataset/test_dataset_file.py
