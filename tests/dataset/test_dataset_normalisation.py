"""Eq. 4 and Eq. 5: the joints go to [0, 1] and come back unchanged."""
import numpy as np
import pytest

from icub_sim.normalisation import PAPER_PRESET, NormalisationError, NormalisationRange
from icub_sim.robot import ARM_JOINTS


def test_round_trip_of_every_recorded_joint(recorded):
    rng = recorded.normalisation
    for action in recorded.actions:
        joints = action.recording.joints_rad
        normalised = rng.normalise(joints)
        assert np.all((normalised >= 0.0) & (normalised <= 1.0)), action.name
        np.testing.assert_allclose(rng.denormalise(normalised), joints, atol=1e-12)


def test_paper_preset_is_the_urdf_limits(recorded):
    from icub_sim.world import World
    world = World.create(recorded.lexicon, physics=False)
    try:
        limits = [world.robot.limits(name) for name in ARM_JOINTS]
    finally:
        world.close()
    assert recorded.normalisation.preset == PAPER_PRESET
    assert recorded.normalisation.lower == tuple(low for low, _ in limits)
    assert recorded.normalisation.upper == tuple(high for _, high in limits)


def test_limits_map_to_zero_and_one():
    rng = NormalisationRange('test', (-1.0, 0.0), (1.0, 2.0))
    np.testing.assert_allclose(rng.normalise([[-1.0, 0.0], [1.0, 2.0], [0.0, 1.0]]),
                               [[0, 0], [1, 1], [0.5, 0.5]])
    np.testing.assert_allclose(rng.denormalise([0.25, 0.75]), [-0.5, 1.5])


def test_a_range_survives_the_file():
    rng = NormalisationRange.around([[0.0, 1.0], [1.0, 3.0]], margin=0.1, preset='recorded')
    assert NormalisationRange.from_dict(rng.to_dict()) == rng
    np.testing.assert_allclose(rng.lower, [-0.1, 0.8])
    np.testing.assert_allclose(rng.upper, [1.1, 3.2])


def test_bad_ranges_and_inputs_are_named():
    with pytest.raises(NormalisationError, match='joint 1'):
        NormalisationRange('bad', (0.0, 1.0), (1.0, 1.0))
    with pytest.raises(NormalisationError, match='2 joints, got 3'):
        NormalisationRange('ok', (0.0, 0.0), (1.0, 1.0)).normalise([0.1, 0.2, 0.3])
    with pytest.raises(NormalisationError, match='preset'):
        NormalisationRange.from_dict({'lower': [0.0]})
