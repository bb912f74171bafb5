"""Joint normalisation to [0, 1] (paper Eq. 4) and back (Eq. 5), with a configurable range.

The range is a configuration value stored with the data: training normalises the recorded
joints with it and the live node de-normalises the network's output with the same numbers.
The `paper` preset is the URDF joint limits, as the paper states; other ranges (a margin
around the recorded joints, say) can be built with `NormalisationRange.around`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_PRESET = 'paper'


class NormalisationError(ValueError):
    """A range that cannot normalise (wrong length, lower not below upper)."""


@dataclass(frozen=True)
class NormalisationRange:
    preset: str
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        if len(self.lower) != len(self.upper):
            raise NormalisationError(f'range {self.preset!r}: {len(self.lower)} lower bounds but '
                                     f'{len(self.upper)} upper bounds')
        for k, (low, high) in enumerate(zip(self.lower, self.upper)):
            if not low < high:
                raise NormalisationError(f'range {self.preset!r}: joint {k} has lower {low} '
                                         f'not below upper {high}')

    @classmethod
    def from_robot(cls, robot, joints, preset: str = PAPER_PRESET) -> 'NormalisationRange':
        """The `paper` preset: the robot's URDF limits for `joints`."""
        limits = [robot.limits(name) for name in joints]
        return cls(preset, tuple(float(low) for low, _ in limits), tuple(float(up) for _, up in limits))

    @classmethod
    def around(cls, joints_rad, margin: float, preset: str) -> 'NormalisationRange':
        """The recorded joints' range widened by `margin` of its span on each side."""
        joints_rad = np.asarray(joints_rad, dtype=float).reshape(-1, np.shape(joints_rad)[-1])
        low, high = joints_rad.min(axis=0), joints_rad.max(axis=0)
        span = np.maximum(high - low, 1e-6)
        return cls(preset, tuple((low - margin * span).tolist()), tuple((high + margin * span).tolist()))

    @classmethod
    def from_dict(cls, data: dict) -> 'NormalisationRange':
        try:
            return cls(str(data['preset']), tuple(float(v) for v in data['lower']),
                       tuple(float(v) for v in data['upper']))
        except (KeyError, TypeError) as err:
            raise NormalisationError(f'normalisation needs preset, lower and upper: {err}') from None

    def to_dict(self) -> dict:
        return {'preset': self.preset, 'lower': list(self.lower), 'upper': list(self.upper)}

    def normalise(self, joints_rad) -> np.ndarray:
        """Eq. 4: (j - Jmin) / (Jmax - Jmin), per joint; works on (..., n) arrays."""
        lower, upper = self._bounds(joints_rad)
        return (np.asarray(joints_rad, dtype=float) - lower) / (upper - lower)

    def denormalise(self, joints_norm) -> np.ndarray:
        """Eq. 5: Jmin + n * (Jmax - Jmin), per joint."""
        lower, upper = self._bounds(joints_norm)
        return lower + np.asarray(joints_norm, dtype=float) * (upper - lower)

    def _bounds(self, values):
        if np.shape(values)[-1] != len(self.lower):
            raise NormalisationError(f'range {self.preset!r} is for {len(self.lower)} joints, '
                                     f'got {np.shape(values)[-1]} values')
        return np.array(self.lower), np.array(self.upper)
