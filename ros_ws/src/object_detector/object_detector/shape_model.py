"""The learned part of the detector: shape prototypes and the big/small area threshold.

A calibration (object_detector.calibrate) renders every lexicon tool at a fixed grid of
positions and yaws, describes each view (descriptors.describe) and stores the descriptors
with their shape label. Classification is the nearest prototype after scaling each
descriptor dimension by its pooled within-class spread, so that no dimension dominates by
its units. The size threshold lies halfway (in log area) between the largest small tool and
the smallest big tool seen in calibration.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = 'icub-perception-shape-model'
MIN_SCALE = 0.02  # a dimension that never varies within a class still gets a finite scale


class ShapeModelError(ValueError):
    """The shape model file is missing, malformed or does not fit the lexicon."""


@dataclass(frozen=True)
class ShapeModel:
    shapes: tuple[str, ...]
    descriptor_names: tuple[str, ...]
    prototypes: np.ndarray   # (N, D)
    labels: np.ndarray       # (N,) index into shapes
    scale: np.ndarray        # (D,)
    big_area_cm2: float

    @classmethod
    def fit(cls, shapes, descriptor_names, descriptors, labels, areas_cm2, big) -> 'ShapeModel':
        descriptors = np.asarray(descriptors, float)
        labels = np.asarray(labels, int)
        areas = np.asarray(areas_cm2, float)
        big = np.asarray(big, bool)
        if not big.any() or big.all():
            raise ShapeModelError('calibration needs both big and small tools')
        largest_small, smallest_big = areas[~big].max(), areas[big].min()
        if largest_small >= smallest_big:
            raise ShapeModelError(f'big and small tools overlap in area: largest small '
                                  f'{largest_small:.1f} cm2 >= smallest big {smallest_big:.1f} cm2')
        residuals = np.concatenate([descriptors[labels == k] - descriptors[labels == k].mean(axis=0)
                                    for k in np.unique(labels)])
        scale = np.maximum(residuals.std(axis=0), MIN_SCALE)
        return cls(tuple(shapes), tuple(descriptor_names), descriptors, labels, scale,
                   math.sqrt(largest_small * smallest_big))

    def classify(self, descriptor) -> tuple[int, float]:
        """(shape index, scaled distance to the nearest prototype)."""
        distances = np.linalg.norm((self.prototypes - np.asarray(descriptor, float)) / self.scale, axis=1)
        nearest = int(np.argmin(distances))
        return int(self.labels[nearest]), float(distances[nearest])

    def is_big(self, area_cm2: float) -> bool:
        return area_cm2 >= self.big_area_cm2

    # --- files ----------------------------------------------------------------------------
    def to_json(self) -> dict:
        return {'format': FORMAT, 'version': 1, 'shapes': list(self.shapes),
                'descriptor_names': list(self.descriptor_names),
                'big_area_cm2': round(self.big_area_cm2, 4),
                'scale': [round(float(s), 6) for s in self.scale],
                'prototypes': [{'shape': self.shapes[label], 'descriptor': [round(float(v), 6) for v in row]}
                               for label, row in zip(self.labels, self.prototypes)]}

    def save(self, path) -> None:
        """One prototype per line, so that a recalibration diffs readably."""
        raw = self.to_json()
        prototypes = raw.pop('prototypes')
        head = json.dumps(raw, indent=1)[:-2]
        lines = ',\n  '.join(json.dumps(p) for p in prototypes)
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(f'{head},\n "prototypes": [\n  {lines}\n ]\n}}\n')

    @classmethod
    def load(cls, path, shapes=None, descriptor_names=None) -> 'ShapeModel':
        """Read a model; if shapes/descriptor_names are given, they must match the file's."""
        try:
            raw = json.loads(Path(path).read_text())
        except FileNotFoundError:
            raise ShapeModelError(f'shape model not found: {path} (run object_detector_calibrate)') from None
        except json.JSONDecodeError as err:
            raise ShapeModelError(f'shape model {path} is not valid JSON: {err}') from None
        if raw.get('format') != FORMAT:
            raise ShapeModelError(f'{path} is not a {FORMAT} file')
        model_shapes = tuple(raw['shapes'])
        if shapes is not None and tuple(shapes) != model_shapes:
            raise ShapeModelError(f'{path} was calibrated for shapes {model_shapes}, the lexicon has '
                                  f'{tuple(shapes)}: run object_detector_calibrate')
        if descriptor_names is not None and tuple(descriptor_names) != tuple(raw['descriptor_names']):
            raise ShapeModelError(f'{path} uses other descriptors: run object_detector_calibrate')
        prototypes = np.array([p['descriptor'] for p in raw['prototypes']], float)
        labels = np.array([model_shapes.index(p['shape']) for p in raw['prototypes']], int)
        return cls(model_shapes, tuple(raw['descriptor_names']), prototypes, labels,
                   np.array(raw['scale'], float), float(raw['big_area_cm2']))
