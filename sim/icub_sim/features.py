"""The 4x4 binary feature matrix of a tool (paper Sect. 4.2.3, Fig. 3).

M11 = size (0 small, 1 big); M12..M14 = colour code; M21..M44 = one-hot shape category.
Row-major, 16 values. The training data and the object detector both use this encoding.
"""
from __future__ import annotations

import numpy as np

from .lexicon import Lexicon, Tool

FEATURE_COUNT = 16
SIZE_INDEX = 0
COLOUR_SLICE = slice(1, 4)
SHAPE_SLICE = slice(4, 16)


def encode_features(big: bool, colour_code, shape_index: int) -> np.ndarray:
    features = np.zeros(FEATURE_COUNT)
    features[SIZE_INDEX] = 1.0 if big else 0.0
    features[COLOUR_SLICE] = colour_code
    features[SHAPE_SLICE.start + shape_index] = 1.0
    return features


def tool_features(tool: Tool) -> np.ndarray:
    return encode_features(tool.is_big, tool.colour_code, tool.shape_index)


def feature_table(lexicon: Lexicon) -> dict[str, np.ndarray]:
    return {tool.name: tool_features(tool) for tool in lexicon.tools}

