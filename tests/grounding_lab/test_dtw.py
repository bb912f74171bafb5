import numpy as np
import pytest

from grounding_lab import dtw


def test_one_dimensional_hand_computed():
    # Best path (0,0) (1,0|1) (2,1): squared costs 0 + 1 + 0 -> sqrt(1) = 1.
    assert dtw.distance([[0.0], [1.0], [2.0]], [[0.0], [2.0]]) == pytest.approx(1.0)


def test_multidimensional_is_root_of_summed_squared_row_distances():
    a = [[0.0, 0.0], [3.0, 4.0]]
    b = [[0.0, 0.0]]
    # Both rows of a match b's only row: 0 + (3^2 + 4^2) = 25 -> 5.
    assert dtw.distance(a, b) == pytest.approx(5.0)
    # Warping absorbs a repeated row: distance 0 between a path and its slowed copy.
    assert dtw.distance([[0, 0], [1, 1], [2, 2]], [[0, 0], [1, 1], [1, 1], [2, 2]]) == pytest.approx(0.0)
    # Equal length, no benefit from warping: plain Euclidean over all rows.
    x = np.array([[0.0, 1.0], [2.0, 0.0]])
    y = np.array([[1.0, 1.0], [2.0, 2.0]])
    assert dtw.distance(x, y) == pytest.approx(np.sqrt(1.0 + 4.0))


def test_matrix_shape_and_diagonal():
    rng = np.random.default_rng(0)
    targets = rng.normal(size=(4, 13, 7))
    m = dtw.matrix(targets[None], targets)
    assert m.shape == (1, 4, 4)
    assert np.allclose(np.diag(m[0]), 0.0) and (m[0] + np.eye(4) > 0).all()


def test_mismatched_dimensions_are_rejected():
    with pytest.raises(ValueError, match="same D"):
        dtw.distance(np.zeros((3, 7)), np.zeros((3, 6)))
