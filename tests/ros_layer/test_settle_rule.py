"""The harness's one rule for "the detector has settled on the placed tool" (icub_graph.settle):
the network's own scene rule, and the placed tool's features. Pure, no graph."""
import numpy as np

from grounding_net.runner import RunnerConfig
from icub_graph.settle import ANY_TOOL, PlacementWatch

KNIFE, HAMMER = np.arange(16.0), np.arange(16.0) + 1
CONFIG = RunnerConfig()
FRAME_S = 1 / 15


def feed(watch, values, start, seconds):
    """The detector saying `values` every frame from `start` for `seconds`; when it settled, or None."""
    t = start
    while t < start + seconds:
        if watch.on_features(t, values):
            return t
        t += FRAME_S
    return None


def test_a_new_tool_is_settled_on_after_the_networks_settle_time():
    watch = PlacementWatch(0.0, HAMMER, KNIFE)
    settled = feed(watch, KNIFE, 0.1, 3.0)
    assert settled is not None and settled - 0.1 >= CONFIG.settle_time - 1e-9
    assert watch.why_not() == ''


def test_the_old_tool_seen_after_the_placement_is_not_taken_for_the_new_one():
    watch = PlacementWatch(0.0, HAMMER, KNIFE)
    assert feed(watch, HAMMER, 0.1, 3.0) is None          # frames of the scene before, or the tool hidden
    assert 'settled on features' in watch.why_not()
    assert feed(watch, KNIFE, 3.1, 3.0) is not None       # then the tool itself


def test_the_same_tool_placed_again_waits_the_same_scene_time():
    watch = PlacementWatch(0.0, KNIFE, KNIFE)
    settled = feed(watch, KNIFE, 0.0, 3.0)
    assert settled is not None and settled >= CONFIG.same_scene_settle - 1e-9


def test_none_settles_on_no_features_and_any_tool_on_whichever():
    assert feed(PlacementWatch(0.0, KNIFE, None), [], 0.1, 3.0) is not None
    assert feed(PlacementWatch(0.0, None, ANY_TOOL), HAMMER, 0.1, 3.0) is not None
    silent = PlacementWatch(0.0, None, KNIFE)
    assert 'said nothing' in silent.why_not()
