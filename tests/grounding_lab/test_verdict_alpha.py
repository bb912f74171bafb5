"""The verdict rule's alpha, at its edge: a paired test shows a difference when p < 0.05 and
the mean difference points the paper's way. p-values near 0 or 1 alone would let an alpha of
0.25 or 0.01 pass; these sit just either side of 0.05."""
import pytest

from grounding_lab import generalisation, stats


def test_alpha_is_five_percent():
    assert stats.ALPHA == 0.05


@pytest.mark.parametrize('p, shown', [(0.0499, True), (0.049, True), (0.05, False), (0.051, False), (0.0501, False)])
@pytest.mark.parametrize('direction', [+1, -1])
def test_beats_at_the_edge_of_alpha(p, shown, direction):
    test = {'p': p, 'mean_difference': 0.1 * direction}
    assert bool(stats.beats(test, direction)) is shown
    assert not stats.beats(test, -direction)   # the other way is never shown, whatever p


def test_no_difference_is_no_direction():
    assert not stats.beats({'p': 0.001, 'mean_difference': 0.0}, +1)
    assert not stats.beats({'p': 0.001, 'mean_difference': 0.0}, -1)


@pytest.mark.parametrize('null_p, vision_p, expected', [
    (0.049, 0.051, {'generalises_beyond_null': True, 'language_needed': False}),
    (0.051, 0.049, {'generalises_beyond_null': False, 'language_needed': True}),
    (0.049, 0.049, {'generalises_beyond_null': True, 'language_needed': True}),
])
def test_the_generalisation_verdict_uses_the_same_alpha(null_p, vision_p, expected):
    tests = {'held_out_vs_stage_II_only_null': {'p': null_p, 'mean_difference': 0.2},
             'held_out_vs_vision_only': {'p': vision_p, 'mean_difference': 0.1}}
    assert generalisation.verdict(tests) == expected
