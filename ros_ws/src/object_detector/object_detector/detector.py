"""The object detector's core: camera frame + eye pose -> the tool's 16 features.

No rclpy here. Steps: segment the largest tool-coloured blob (segmentation), name its colour
from its hue (colours), map its pixels onto the table plane (table_geometry) and describe the
metric silhouette (descriptors), then size = area threshold and shape = nearest calibrated
prototype (shape_model). The features are icub_sim.features.encode_features of what was
seen, the same encoding the training data uses. When the image does not show a whole,
recognisable tool the detection says why and carries no features.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import cv2
import numpy as np

from icub_sim.features import encode_features
from perception_geometry.table_geometry import TOOL_TOP_HEIGHT, EyePose, TablePlane

from .colours import circular_mean_hue, colour_classes, nearest_colour
from .descriptors import DescriptorError, describe
from .segmentation import Blob, SegmentationParams, find_tool, hsv_planes
from .shape_model import ShapeModel


class Status(enum.Enum):
    TOOL = 'tool'                # a tool seen whole and recognised: features valid
    NO_TOOL = 'no_tool'          # nothing tool-coloured in view
    AT_BORDER = 'at_border'      # the blob is cut by the image border: shape unknown
    TOUCHES_ARM = 'touches_arm'  # the arm touches the blob and may hide part of it
    OFF_TABLE = 'off_table'      # the blob does not map onto the table plane
    UNSURE = 'unsure'            # colour or shape too far from anything known


@dataclass(frozen=True)
class DetectorParams:
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    tool_top_height: float = TOOL_TOP_HEIGHT   # m above the table (the plane measured on)
    metres_per_px: float = 0.001     # top-view resolution
    top_view_margin: float = 0.01    # m around the blob
    max_top_view_px: int = 600
    max_hue_distance: float = 20.0   # 0..256 scale; lexicon colours are >= 38 apart
    max_shape_distance: float = 25.0  # scaled descriptor distance to the nearest prototype


@dataclass
class Detection:
    status: Status
    blob: Blob | None = None
    features: np.ndarray | None = None
    colour: str | None = None
    big: bool | None = None
    shape: str | None = None
    area_cm2: float | None = None
    shape_distance: float | None = None
    descriptor: np.ndarray | None = None
    reason: str = ''

    def summary(self) -> dict:
        out = {'status': self.status.value}
        if self.blob is not None:
            out['centroid'] = [round(self.blob.centroid[0], 1), round(self.blob.centroid[1], 1)]
            out['area_px'] = self.blob.area_px
        for key in ('colour', 'shape'):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.big is not None:
            out['size'] = 'big' if self.big else 'small'
        if self.area_cm2 is not None:
            out['area_cm2'] = round(self.area_cm2, 1)
        if self.shape_distance is not None:
            out['shape_distance'] = round(self.shape_distance, 2)
        if self.reason:
            out['reason'] = self.reason
        return out


class ObjectDetector:
    def __init__(self, lexicon, shape_model: ShapeModel, camera_matrix, table_top_z: float,
                 params: DetectorParams = DetectorParams()):
        self.lexicon = lexicon
        self.shape_model = shape_model
        self.params = params
        self.colours = colour_classes(lexicon)
        self.plane = TablePlane(camera_matrix, table_top_z + params.tool_top_height)
        self.table_top_z = table_top_z

    def set_camera_matrix(self, camera_matrix) -> None:
        self.plane = TablePlane(camera_matrix, self.plane.height)

    def detect(self, rgb: np.ndarray, eye: EyePose) -> Detection:
        blob = find_tool(rgb, self.params.segmentation)
        if blob is None:
            return Detection(Status.NO_TOOL, reason='no tool-coloured blob in view')
        colour, hue_error = self._colour(rgb, blob)
        if blob.touches_border:
            return Detection(Status.AT_BORDER, blob, colour=colour,
                             reason='the blob is cut by the image border')
        if blob.touches_arm:
            return Detection(Status.TOUCHES_ARM, blob, colour=colour,
                             reason='the arm touches the blob and may hide part of it')
        if hue_error > self.params.max_hue_distance:
            return Detection(Status.UNSURE, blob, reason=f'hue {hue_error:.0f} away from every lexicon colour')
        return self._measure(blob, eye, colour)

    def _colour(self, rgb: np.ndarray, blob: Blob) -> tuple[str, float]:
        x, y, w, h = blob.bbox
        hue = hsv_planes(rgb[y:y + h, x:x + w])[0][blob.mask[y:y + h, x:x + w]]
        colour, error = nearest_colour(circular_mean_hue(hue), self.colours)
        return colour.name, error

    def _measure(self, blob: Blob, eye: EyePose, colour: str) -> Detection:
        p = self.params
        try:
            descriptor, area_cm2 = measure_silhouette(self.plane, blob, eye, p)
        except OffTable as err:
            return Detection(Status.OFF_TABLE, blob, colour=colour, reason=str(err))
        except DescriptorError as err:
            return Detection(Status.UNSURE, blob, colour=colour, reason=str(err))
        shape_index, distance = self.shape_model.classify(descriptor)
        big = self.shape_model.is_big(area_cm2)
        shape = self.shape_model.shapes[shape_index]
        common = dict(blob=blob, colour=colour, big=big, shape=shape, area_cm2=area_cm2,
                      shape_distance=distance, descriptor=descriptor)
        if distance > p.max_shape_distance:
            return Detection(Status.UNSURE, reason=f'shape {distance:.1f} away from every prototype',
                             **common)
        code = next(c.code for c in self.colours if c.name == colour)
        lexicon_index = self.lexicon.shapes.index(shape)
        return Detection(Status.TOOL, features=encode_features(big, code, lexicon_index), **common)


class OffTable(ValueError):
    """The blob does not map onto the table plane."""


def measure_silhouette(plane: TablePlane, blob: Blob, eye: EyePose,
                       params: DetectorParams) -> tuple[np.ndarray, float]:
    """(descriptor, area in cm2) of the blob's top view. OffTable, DescriptorError."""
    view = plane.top_view(eye, blob.mask, blob.bbox, params.metres_per_px, params.top_view_margin,
                          params.max_top_view_px)
    if view is None:
        raise OffTable('the blob does not lie on the table plane in view')
    area_cm2 = float(np.count_nonzero(view.mask)) * (params.metres_per_px * 100) ** 2
    return describe(view), area_cm2


def segmented_image(rgb: np.ndarray, detection: Detection) -> np.ndarray:
    """The tool's pixels in their colours on black, outlined; black when nothing was found."""
    out = np.zeros_like(rgb)
    if detection.blob is None:
        return out
    mask = detection.blob.mask
    out[mask] = rgb[mask]
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    outline = (255, 255, 255) if detection.status is Status.TOOL else (128, 128, 128)
    cv2.drawContours(out, contours, -1, outline, 1)
    return out
