"""Detection: segment a frame and place each blob on the table in the robot frame (m).

A blob is an object's whole silhouette (top face plus visible sides); its centroid is, to within
about a millimetre, the image of the object's centre at half its height. So each blob is mapped
through the plane z = height/2, which keeps perspective from shifting tall objects.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from arborist.vision.colours import DEFAULT_COLOURS, ColourRange
from arborist.vision.errors import VisionError
from arborist.vision.segment import Blob, Segmenter


class TableMapping(Protocol):
    """Anything mapping pixels (N, 2) at height z_m to table (x, y) m, e.g. a Calibration."""

    def to_table(self, pixels: np.ndarray, z_m: float | np.ndarray = 0.0) -> np.ndarray: ...


class AreaFilter(Protocol):
    """A table region (e.g. arborist.world.Region) with contains((x, y)) -> bool."""

    def contains(self, xy: np.ndarray, margin_m: float = 0.0) -> bool: ...


@dataclass(frozen=True)
class Detection:
    """An object found in a frame: colour, table position (x, y) m, and its blob in pixels."""

    colour: str
    position_m: np.ndarray
    blob: Blob

    @property
    def centroid_px(self) -> tuple[float, float]:
        """The blob centroid, px."""
        return self.blob.centroid_px


class Detector:
    """Finds and locates objects of the given colours.

    object_height_m: the objects' height (one number, or per colour) so each is mapped at half
    height. region: if given, only detections inside it are kept (e.g. the camera workspace, so
    objects already in the bins are ignored).
    """

    def __init__(
        self,
        mapping: TableMapping,
        colours: Sequence[ColourRange] = DEFAULT_COLOURS,
        *,
        object_height_m: float | Mapping[str, float] = 0.03,
        region: AreaFilter | None = None,
        min_area_px: int = 60,
    ) -> None:
        self.mapping = mapping
        self.segmenter = Segmenter(colours, min_area_px=min_area_px)
        names = [c.name for c in colours]
        if isinstance(object_height_m, Mapping):
            missing = sorted(set(names) - set(object_height_m))
            if missing:
                raise VisionError(f"object_height_m has no height for colour(s) {missing}")
            heights = {n: float(object_height_m[n]) for n in names}
        else:
            heights = dict.fromkeys(names, float(object_height_m))
        bad = {n: h for n, h in heights.items() if not (0 <= h < 1.0)}
        if bad:
            raise VisionError(f"object heights must be in 0..1 m, got {bad}")
        self.heights_m = heights
        self.region = region

    def detect(self, frame_bgr: np.ndarray) -> list[Detection]:
        """All located objects in the frame (one colour conversion for all colours)."""
        blobs = self.segmenter.segment(frame_bgr)
        if not blobs:
            return []
        pixels = np.array([b.centroid_px for b in blobs])
        z = np.array([self.heights_m[b.colour] / 2 for b in blobs])
        table = self.mapping.to_table(pixels, z)
        found = [Detection(b.colour, table[i].copy(), b) for i, b in enumerate(blobs)]
        if self.region is not None:
            found = [d for d in found if self.region.contains(d.position_m)]
        return found
