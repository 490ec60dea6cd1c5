"""Colour segmentation: one BGR->HSV conversion per frame serves every colour.

Per frame: convert once; per colour: a hue range test (two for red's wrap) ANDed with that
colour's saturation/value range, an opening (removes sensor-noise specks) and a closing (fills
pinholes), then external contours. Each blob's area and centroid are its exact pixel moments
inside its own contour.

`segment` does the per-colour work only in regions of interest. One test over the whole frame
marks the candidate pixels (saturation and value within any colour's range: a superset of every
colour's pixels); a 4x smaller map says which 4x4 cells hold one, and the bounding box of each
connected group of cells is a core. A blob lies within r px of its own group's cells: with an
odd kernel the opening only removes pixels and the closing adds at most r, its radius (an even
kernel, off-centre, is given r = its size). Cores closer than
2r are united, so each blob lies in exactly one core widened by r. A region is its core padded by
5r + 2: the masks there differ from the whole frame's only within 4r of the region's edge (the
opening and closing reach 2r each), away from the blob. So the blobs whose box lies in their
core (+r) are exactly the blobs of the whole frame, each found once, at a fraction of the work
(objects cover a few % of the frame). A frame with candidates nearly everywhere (> 1/4 of the
cells, or > 64 groups) is processed whole, as it is with use_regions=False.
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
    `use_regions=False` processes every frame whole (the same blobs, more work: for comparison).
    """

    def __init__(
        self,
        colours: Sequence[ColourRange] = DEFAULT_COLOURS,
        *,
        min_area_px: int = 60,
        kernel_px: int = 3,
        use_regions: bool = True,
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
        self._groups = _label_groups(self.colours)
        bounds = [c.sv_bounds() for c in self.colours]
        self._candidate_low = (0, min(s[0] for s, _ in bounds), min(v[0] for _, v in bounds))
        self._candidate_high = (255, max(s[1] for s, _ in bounds), max(v[1] for _, v in bounds))
        self.use_regions = use_regions
        # how far the cleaned mask can reach past the raw one: a symmetric (odd) kernel's radius;
        # an even kernel's anchor is off-centre, so its opening shifts as well as trims
        self._reach_px = kernel_px // 2 if kernel_px % 2 else kernel_px

    def hsv(self, frame_bgr: np.ndarray) -> np.ndarray:
        """The frame's HSV_FULL image (hue 0..255), the one conversion shared by all colours."""
        if frame_bgr is None or frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3:
            shape = None if frame_bgr is None else frame_bgr.shape
            raise VisionError(f"expected a BGR image of shape (H, W, 3), got {shape}")
        if frame_bgr.dtype != np.uint8:
            raise VisionError(f"expected an 8-bit BGR image, got dtype {frame_bgr.dtype}")
        return cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2HSV_FULL)

    def masks(self, frame_bgr: np.ndarray) -> dict[str, np.ndarray]:
        """The cleaned binary mask (0/255) of every colour over the whole frame."""
        return self._masks(self.hsv(frame_bgr))

    def segment(self, frame_bgr: np.ndarray) -> list[Blob]:
        """All blobs of all colours in the frame: by colour, largest first (ties by position)."""
        hsv = self.hsv(frame_bgr)
        found: dict[str, list[Blob]] = {c.name: [] for c in self.colours}
        for (x0, y0, x1, y1), core in self.regions(hsv):
            masks = self._masks(hsv[y0:y1, x0:x1], every=False)
            for name, mask in masks.items():
                blobs = self._blobs(name, mask, x0, y0)
                found[name].extend(b for b in blobs if _inside(b, core, self._reach_px))
        return [blob for blobs in found.values() for blob in sorted(blobs, key=_size_then_place)]

    def regions(self, hsv: np.ndarray) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
        """Regions of interest (x0, y0, x1, y1) px, each with its core box (x0, y0, x1, y1):
        every blob lies in exactly one core, and is found whole in that core's region."""
        height, width = hsv.shape[:2]
        whole = [((0, 0, width, height), (0, 0, width, height))]
        if not self.use_regions:
            return whole
        candidates = cv2.inRange(hsv, self._candidate_low, self._candidate_high)
        cell = _CELL_PX
        rows, cols = -(-height // cell), -(-width // cell)
        if rows * cell != height or cols * cell != width:
            candidates = cv2.copyMakeBorder(
                candidates, 0, rows * cell - height, 0, cols * cell - width, cv2.BORDER_CONSTANT
            )
        cells = cv2.resize(candidates, (cols, rows), interpolation=cv2.INTER_AREA)  # > 0: any
        outlines, _ = cv2.findContours(cells, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        if len(outlines) > _MAX_REGIONS or cv2.countNonZero(cells) * 4 > rows * cols:
            return whole
        cores = []  # a group inside another's hole has no outline of its own: it is in that box
        for outline in outlines:
            cx, cy, cw, ch = cv2.boundingRect(outline)
            cores.append(
                [cx * cell, cy * cell, min(width, (cx + cw) * cell), min(height, (cy + ch) * cell)]
            )
        reach = self._reach_px
        pad = 5 * reach + 2
        return [
            (
                (max(0, x0 - pad), max(0, y0 - pad), min(width, x1 + pad), min(height, y1 + pad)),
                (x0, y0, x1, y1),
            )
            for x0, y0, x1, y1 in _merge_near(cores, 2 * reach)
        ]

    def _masks(self, hsv: np.ndarray, *, every: bool = True) -> dict[str, np.ndarray]:
        """The cleaned mask of each colour in an HSV image (a frame or a region of one); with
        every=False only of the colours that have a pixel there before cleaning.

        One hue look-up per group of colours sharing saturation/value bounds (bit j: hue in
        colour j's range) ANDed with that group's saturation/value mask labels every pixel; a
        colour's mask is its bit of the labels.
        """
        hue = hsv[:, :, 0]
        result = {}
        for (s_lo, s_hi), (v_lo, v_hi), lut, members in self._groups:
            sv = cv2.inRange(hsv, (0, s_lo, v_lo), (255, s_hi, v_hi))
            labels = cv2.bitwise_and(cv2.LUT(hue, lut), sv)
            present = int(np.bitwise_or.reduce(labels, axis=None)) if labels.size else 0
            for bit, name in members:
                if not (every or present & bit):
                    continue
                mask = cv2.compare(cv2.bitwise_and(labels, bit), 0, cv2.CMP_GT)
                mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._kernel)
                result[name] = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._kernel)
        return result

    def _blobs(self, name: str, mask: np.ndarray, x0: int = 0, y0: int = 0) -> list[Blob]:
        """The blobs of one colour's mask; (x0, y0) px is the mask's place in the frame."""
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
            x, y = x + x0, y + y0
            centroid = (x + m["m10"] / m["m00"], y + m["m01"] / m["m00"])
            found.append(Blob(name, centroid, area, (x, y, w, h)))
        return found


_CELL_PX = 4
"""Side of the cells of the candidate map, px."""

_MAX_REGIONS = 64
"""More candidate components than this and the frame is processed whole."""


def _size_then_place(blob: Blob) -> tuple[int, float, float]:
    """Sort key: largest first, then top to bottom, left to right."""
    return -blob.area_px, blob.centroid_px[1], blob.centroid_px[0]


def _label_groups(colours: Sequence[ColourRange]) -> list[tuple]:
    """Colours grouped by saturation/value bounds, at most 8 a group (one bit each of a uint8):
    (saturation bounds, value bounds, 256-entry hue look-up table of bits, [(bit, name)])."""
    groups: dict[tuple, list[ColourRange]] = {}
    for colour in colours:
        groups.setdefault(colour.sv_bounds(), []).append(colour)
    out = []
    for (s_bounds, v_bounds), members in groups.items():
        for start in range(0, len(members), 8):
            lut = np.zeros(256, np.uint8)
            chunk = []
            for j, colour in enumerate(members[start : start + 8]):
                for lo, hi in colour.hue_bounds():
                    lut[lo : hi + 1] |= 1 << j
                chunk.append((1 << j, colour.name))
            out.append((s_bounds, v_bounds, lut, chunk))
    return out


def _merge_near(boxes: list[list[int]], gap: int) -> list[list[int]]:
    """Boxes [x0, y0, x1, y1] united until no two come within `gap` px of each other (so boxes
    widened by gap/2 do not overlap)."""
    merged = True
    while merged:
        merged = False
        out: list[list[int]] = []
        for box in boxes:
            for other in out:
                if not (
                    box[0] >= other[2] + gap
                    or other[0] >= box[2] + gap
                    or box[1] >= other[3] + gap
                    or other[1] >= box[3] + gap
                ):
                    other[:] = [min(other[0], box[0]), min(other[1], box[1]),
                                max(other[2], box[2]), max(other[3], box[3])]  # fmt: skip
                    merged = True
                    break
            else:
                out.append(box)
        boxes = out
    return boxes


def _inside(blob: Blob, core: tuple[int, ...], margin: int) -> bool:
    """Whether the blob's box lies within the core box (x0, y0, x1, y1) widened by margin px."""
    x, y, w, h = blob.bbox_px
    return (
        x >= core[0] - margin
        and y >= core[1] - margin
        and x + w <= core[2] + margin
        and y + h <= core[3] + margin
    )
