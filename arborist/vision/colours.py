"""Colour classes for segmentation, as thresholds in HSV (hue in degrees, saturation/value 0..1).

HSV separates the work cell's colours best: the table, bins and checkerboard are unsaturated, the
objects are saturated, and hue is unchanged by the uneven lighting that scales value. A hue range
whose low end is above its high end wraps through 0 degrees (red: 340..20). Missions add colours
with `colour_from_mapping`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import msgspec

from arborist.vision.errors import VisionError


class ColourRange(msgspec.Struct, frozen=True):
    """One colour class: hue_deg (lo, hi), wrapping if lo > hi; saturation, value (lo, hi) 0..1."""

    name: str
    hue_deg: tuple[float, float]
    saturation: tuple[float, float] = (0.35, 1.0)
    value: tuple[float, float] = (0.15, 1.0)

    def __post_init__(self) -> None:
        if not self.name:
            raise VisionError("a colour needs a name")
        for field_name, (lo, hi), top in (
            ("hue_deg", self.hue_deg, 360.0),
            ("saturation", self.saturation, 1.0),
            ("value", self.value, 1.0),
        ):
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= top and 0 <= hi <= top):
                raise VisionError(
                    f"colour '{self.name}': {field_name} must lie in 0..{top:g}, got {(lo, hi)}"
                )
            if field_name != "hue_deg" and lo > hi:
                raise VisionError(f"colour '{self.name}': {field_name} low {lo} exceeds high {hi}")

    @property
    def wraps(self) -> bool:
        """Whether the hue range passes through 0 degrees (red)."""
        return self.hue_deg[0] > self.hue_deg[1]

    def hue_bounds(self) -> list[tuple[int, int]]:
        """Inclusive hue ranges on the HSV_FULL scale (0..255); two when the hue wraps."""
        h_lo, h_hi = (round(h * 255.0 / 360.0) % 256 for h in self.hue_deg)
        if self.wraps:
            return [(h_lo, 255), (0, h_hi)]
        return [(h_lo, h_hi)]

    def sv_bounds(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """Inclusive saturation and value ranges on the 0..255 scale."""
        s_lo, s_hi = (round(v * 255.0) for v in self.saturation)
        v_lo, v_hi = (round(v * 255.0) for v in self.value)
        return (s_lo, s_hi), (v_lo, v_hi)


YELLOW = ColourRange("yellow", (40.0, 75.0))
GREEN = ColourRange("green", (90.0, 170.0))
BLUE = ColourRange("blue", (195.0, 255.0))
RED = ColourRange("red", (340.0, 20.0))

DEFAULT_COLOURS: tuple[ColourRange, ...] = (YELLOW, GREEN, BLUE)
"""The seed's three object colours."""

BUILTIN_COLOURS: dict[str, ColourRange] = {c.name: c for c in (YELLOW, GREEN, BLUE, RED)}


def _pair(data: Mapping[str, Any], key: str, default: tuple[float, float] | None, name: str):
    value = data.get(key, default)
    if value is None:
        raise VisionError(f"colour '{name}': missing field '{key}'")
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or any(isinstance(v, bool) or not isinstance(v, int | float) for v in value)
    ):
        raise VisionError(f"colour '{name}': {key} must be two numbers [low, high], got {value!r}")
    return float(value[0]), float(value[1])


def colour_from_mapping(name: str, data: Mapping[str, Any]) -> ColourRange:
    """A colour from a mission's thresholds: {hue_deg: [lo, hi], saturation: [..], value: [..]}."""
    if not isinstance(data, Mapping):
        raise VisionError(f"colour '{name}': expected a mapping of thresholds, got {data!r}")
    unknown = set(data) - {"hue_deg", "saturation", "value"}
    if unknown:
        raise VisionError(
            f"colour '{name}': unknown field(s) {sorted(unknown)}; use hue_deg, saturation, value"
        )
    return ColourRange(
        name,
        _pair(data, "hue_deg", None, name),
        _pair(data, "saturation", (0.35, 1.0), name),
        _pair(data, "value", (0.15, 1.0), name),
    )
