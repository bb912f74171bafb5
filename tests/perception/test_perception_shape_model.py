"""The calibrated shape model: file round trip, lexicon checks, and that calibration reproduces it."""
import numpy as np
import pytest

from object_detector.calibrate import DEFAULT_MODEL_PATH, calibration_poses, collect
from object_detector.descriptors import NAMES
from object_detector.detector import DetectorParams
from object_detector.shape_model import ShapeModel, ShapeModelError


def test_committed_model_matches_the_lexicon(world):
    model = ShapeModel.load(DEFAULT_MODEL_PATH, world.lexicon.shapes, NAMES)
    assert set(model.labels.tolist()) == set(range(len(world.lexicon.shapes)))
    assert model.prototypes.shape[1] == len(NAMES)


def test_save_load_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    descriptors = rng.normal(size=(6, len(NAMES)))
    model = ShapeModel.fit(('a', 'b', 'c'), NAMES, descriptors, [0, 0, 1, 1, 2, 2],
                           [10, 12, 60, 70, 20, 22], [False, False, True, True, False, False])
    assert model.big_area_cm2 == pytest.approx(np.sqrt(22 * 60))
    model.save(tmp_path / 'model.json')
    again = ShapeModel.load(tmp_path / 'model.json', ('a', 'b', 'c'), NAMES)
    assert np.allclose(again.prototypes, model.prototypes, atol=1e-6)
    assert again.classify(descriptors[3])[0] == 1


def test_overlapping_sizes_are_refused():
    with pytest.raises(ShapeModelError, match='overlap in area'):
        ShapeModel.fit(('a', 'b'), NAMES, np.zeros((2, len(NAMES))), [0, 1], [50, 40], [False, True])


def test_a_model_for_other_shapes_is_refused(tmp_path):
    with pytest.raises(ShapeModelError, match='run object_detector_calibrate'):
        ShapeModel.load(DEFAULT_MODEL_PATH, ('bar', 'comb'), NAMES)
    with pytest.raises(ShapeModelError, match='not found'):
        ShapeModel.load(tmp_path / 'missing.json')


def test_calibration_reproduces_the_committed_prototypes(neutral, kinematics):
    # The first yaw at the placement centre, for every tool: one 13-value row each in the file.
    poses = calibration_poses()
    centre_first = poses[4 * 8]
    descriptors, labels, _, _ = collect(neutral, kinematics, DetectorParams(), [centre_first],
                                        log=lambda *_: None)
    committed = ShapeModel.load(DEFAULT_MODEL_PATH)
    for descriptor, label in zip(descriptors, labels):
        rows = committed.prototypes[committed.labels == label]
        assert np.min(np.abs(rows - np.round(descriptor, 6)).max(axis=1)) < 1e-5
