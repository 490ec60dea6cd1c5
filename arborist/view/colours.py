"""Colours of the live view: node statuses, object colours and the cell's fixed parts.

Colours are (r, g, b) floats in 0..1, the form meshcat's `set_property("color", ...)` takes, or
0xRRGGBB integers for materials. The status palette follows py_trees' own (green success, red
failure, amber running, grey idle) so the panel reads like `py_trees.display`.
"""

from __future__ import annotations

from collections.abc import Mapping

from arborist.palette import PALETTE_RGB

RGB = tuple[float, float, float]

#: py_trees status names (`Status.value`) and their panel colours.
STATUS_COLOURS: Mapping[str, RGB] = {
    "RUNNING": (1.00, 0.72, 0.10),
    "SUCCESS": (0.25, 0.80, 0.30),
    "FAILURE": (0.90, 0.20, 0.18),
    "INVALID": (0.72, 0.72, 0.72),
}

#: Named object and bin colours a world may use (the sim camera's palette, as 0..1 floats, plus
#: a few neutral names); unknown names fall back to NEUTRAL.
NAMED_COLOURS: Mapping[str, RGB] = {
    **{name: (r / 255, g / 255, b / 255) for name, (r, g, b) in PALETTE_RGB.items()},
    "white": (0.95, 0.95, 0.95),
    "black": (0.10, 0.10, 0.10),
    "grey": (0.50, 0.50, 0.50),
    "gray": (0.50, 0.50, 0.50),
}

NEUTRAL: RGB = (0.60, 0.60, 0.60)
ARM = 0xE07020
ARM_JOINT = 0x303840
GRIPPER = 0x404850
TABLE = 0xC8B89A
FRUSTUM = 0x2060C0
TRAJECTORY = 0xD02090
DETECTION = 0xFF00FF


def to_hex(rgb: RGB) -> int:
    """(r, g, b) in 0..1 -> 0xRRGGBB."""
    r, g, b = (max(0, min(255, round(c * 255))) for c in rgb)
    return (r << 16) | (g << 8) | b


def named_colour(name: str | RGB | None) -> RGB:
    """An object's colour by name ('yellow') or as an (r, g, b) triple in 0..1."""
    if name is None:
        return NEUTRAL
    if isinstance(name, str):
        return NAMED_COLOURS.get(name.strip().lower(), NEUTRAL)
    values = tuple(float(c) for c in name)
    if len(values) != 3:
        raise ValueError(f"a colour needs 3 components (r, g, b in 0..1), got {name!r}")
    scale = 255.0 if max(values) > 1.0 else 1.0
    return (values[0] / scale, values[1] / scale, values[2] / scale)
