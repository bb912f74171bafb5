"""Naming the tool's colour: the hue of its pixels, nearest to one of the lexicon's colours."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .segmentation import HUE_FULL


@dataclass(frozen=True)
class ColourClass:
    name: str
    code: tuple[int, ...]
    hue: float  # 0..256, OpenCV FULL scale


def hue_of_rgb(rgb) -> float:
    pixel = np.array([[[round(255 * c) for c in rgb]]], np.uint8)
    return float(cv2.cvtColor(pixel, cv2.COLOR_RGB2HSV_FULL)[0, 0, 0])


def colour_classes(lexicon) -> list[ColourClass]:
    return [ColourClass(name, tuple(entry['code']), hue_of_rgb(entry['rgb']))
            for name, entry in lexicon.raw['colours'].items()]


def hue_distance(a, b):
    d = np.abs(np.asarray(a, float) - b) % HUE_FULL
    return np.minimum(d, HUE_FULL - d)


def circular_mean_hue(hues: np.ndarray) -> float:
    angles = hues.astype(float) * (2 * np.pi / HUE_FULL)
    mean = np.arctan2(np.sin(angles).mean(), np.cos(angles).mean())
    return float(mean % (2 * np.pi) * HUE_FULL / (2 * np.pi))


def nearest_colour(hue: float, classes: list[ColourClass]) -> tuple[ColourClass, float]:
    distances = [float(hue_distance(hue, c.hue)) for c in classes]
    best = int(np.argmin(distances))
    return classes[best], distances[best]
