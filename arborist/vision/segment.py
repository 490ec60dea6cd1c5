"""Colour segmentation: one BGR->HSV conversion per frame serves every colour.

Per frame: convert once, split the channels once, and build one saturation/value mask per
distinct saturation/value range; per colour: a hue range test (two for red's wrap) ANDed with it,
an opening (removes sensor-noise specks) and a closing (fills pinholes), then external contours.
Each blob's area and centroid are its exact pixel moments inside its own contour.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from arborist.vision.colours import DEFAULT_COLOURS, ColourRange
from arborist.vision.errors import VisionError


@dataclass(frozen=True)
class Blob:
    """A connected region of one colour: centroid (px, sub-pixel), area (px²), bbox (x, y, w, h)."""

    colour: str
    centroid_px: tuple[float, float]
    area_px: int
    bbox_px: tuple[int, int, int, int]


class Segmenter:
    """Finds blobs of each colour in a BGR frame.

    `min_area_px` drops specks the opening leaves; `kernel_px` sizes the opening and closing.
    """

    def __init__(
        self,
        colours: Sequence[ColourRange] = DEFAULT_COLOURS,
        *,
        min_area_px: int = 60,
        kernel_px: int = 3,
    ) -> None:
        names = [c.name for c in colours]
        if not names or len(set(names)) != len(names):
            raise VisionError(f"colours must be a non-empty list of unique names, got {names}")
        if min_area_px < 1 or kernel_px < 1:
            raise VisionError(
                f"min_area_px and kernel_px must be >= 1, got {min_area_px}, {kernel_px}"
            )
        self.colours = tuple(colours)
        self.min_area_px = min_area_px
        self._kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kernel_px, kernel_px))

    def hsv(self, frame_bgr: np.ndarray) -> np.ndarray:
        """The frame's HSV_FULL image (hue 0..255), the one conversion shared by all colours."""
        if frame_bgr is None or frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3:
            shape = None if frame_bgr is None else frame_bgr.shape
            raise VisionError(f"expected a BGR image of shape (H, W, 3), got {shape}")
        if frame_bgr.dtype != np.uint8:
            raise VisionError(f"expected an 8-bit BGR image, got dtype {frame_bgr.dtype}")
        return cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV_FULL)

    def masks(self, frame_bgr: np.ndarray) -> dict[str, np.ndarray]:
        """The cleaned binary mask (0/255) of every colour, from one conversion."""
        hue, sat, val = cv2.split(self.hsv(frame_bgr))
        sv_masks: dict[tuple, np.ndarray] = {}
        result = {}
        for colour in self.colours:
            sv = colour.sv_bounds()
            if sv not in sv_masks:
                (s_lo, s_hi), (v_lo, v_hi) = sv
                sv_masks[sv] = cv2.bitwise_and(
                    cv2.inRange(sat, s_lo, s_hi), cv2.inRange(val, v_lo, v_hi)
                )
            ranges = colour.hue_bounds()
            mask = cv2.inRange(hue, *ranges[0])
            for lo, hi in ranges[1:]:
                mask = cv2.bitwise_or(mask, cv2.inRange(hue, lo, hi))
            mask = cv2.bitwise_and(mask, sv_masks[sv])
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._kernel)
            result[colour.name] = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._kernel)
        return result

    def segment(self, frame_bgr: np.ndarray) -> list[Blob]:
        """All blobs of all colours in the frame, largest first within each colour."""
        blobs: list[Blob] = []
        for name, mask in self.masks(frame_bgr).items():
            blobs.extend(self._blobs(name, mask))
        return blobs

    def _blobs(self, name: str, mask: np.ndarray) -> list[Blob]:
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        found = []
        for contour in contours:
            x, y, w, h = cv2.boundingRect(contour)
            if w * h < self.min_area_px:
                continue
            own = np.zeros((h, w), np.uint8)
            cv2.drawContours(own, [contour], -1, 255, thickness=cv2.FILLED, offset=(-x, -y))
            pixels = cv2.bitwise_and(own, mask[y : y + h, x : x + w])
            m = cv2.moments(pixels, binaryImage=True)
            area = round(m["m00"])
            if area < self.min_area_px:
                continue
            centroid = (x + m["m10"] / m["m00"], y + m["m01"] / m["m00"])
            found.append(Blob(name, centroid, area, (x, y, w, h)))
        return sorted(found, key=lambda b: -b.area_px)
