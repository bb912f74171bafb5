"""The detector's border check on all four edges of the frame: a blob that touches an edge is
cut by it (its shape unknown), one a pixel inside is whole; the detector then gives a target
but no features (Status.AT_BORDER)."""
import numpy as np
import pytest

from object_detector.segmentation import find_tool

TABLE = (198, 188, 169)
BLUE_TOOL = (24, 55, 235)
H, W = 240, 320
SIZE = (20, 30)   # rows, columns of the synthetic tool


def frame_with_tool(top, left):
    image = np.zeros((H, W, 3), np.uint8)
    image[:] = TABLE
    image[top:top + SIZE[0], left:left + SIZE[1]] = BLUE_TOOL
    return image


# (top, left) of the blob: touching each edge, then one pixel away from it
EDGES = {
    'left': ((100, 0), (100, 1)),
    'right': ((100, W - SIZE[1]), (100, W - SIZE[1] - 1)),
    'top': ((0, 150), (1, 150)),
    'bottom': ((H - SIZE[0], 150), (H - SIZE[0] - 1, 150)),
}


@pytest.mark.parametrize('edge', sorted(EDGES))
def test_a_blob_touching_an_edge_is_cut_by_the_border(edge):
    blob = find_tool(frame_with_tool(*EDGES[edge][0]))
    assert blob is not None and blob.area_px == SIZE[0] * SIZE[1]
    assert blob.touches_border


@pytest.mark.parametrize('edge', sorted(EDGES))
def test_a_blob_one_pixel_inside_an_edge_is_whole(edge):
    blob = find_tool(frame_with_tool(*EDGES[edge][1]))
    assert blob is not None and blob.area_px == SIZE[0] * SIZE[1]
    assert not blob.touches_border


@pytest.mark.parametrize('corner', [(0, 0), (0, W - SIZE[1]), (H - SIZE[0], 0), (H - SIZE[0], W - SIZE[1])])
def test_a_blob_in_a_corner_is_cut(corner):
    assert find_tool(frame_with_tool(*corner)).touches_border


@pytest.mark.parametrize('edge', sorted(EDGES))
def test_the_detector_gives_a_target_but_no_features_for_a_blob_at_any_edge(detector, edge):
    from object_detector.detector import Status

    # The border is judged before any measuring, so no eye pose is needed for it.
    detection = detector.detect(frame_with_tool(*EDGES[edge][0]), eye=None)
    assert detection.status is Status.AT_BORDER and detection.features is None
    assert detection.blob is not None and detection.blob.area_px == SIZE[0] * SIZE[1]
