"""The behaviour-tree panel: which rows it shows, and the node statuses it colours.

A `TreeLayout` is the tree flattened in pre-order (parents above children, indented by depth),
built from a live py_trees root or from a recorded run's header, so the live view and replay
draw the same panel. Statuses are py_trees `Status` values ('RUNNING', 'SUCCESS', 'FAILURE',
'INVALID'); 'INVALID' is a node that has not run yet or was reset (shown as idle).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

STATUSES = ("RUNNING", "SUCCESS", "FAILURE", "INVALID")
_ALIASES = {"IDLE": "INVALID", "NONE": "INVALID", "R": "RUNNING", "S": "SUCCESS", "F": "FAILURE"}
_ALIASES.update({"I": "INVALID", "-": "INVALID"})
STATUS_LETTERS = {"RUNNING": "R", "SUCCESS": "S", "FAILURE": "F", "INVALID": "I"}


class TreeLayoutError(ValueError):
    """A tree layout (from a recorded run) is malformed; the message names the row and field."""


@dataclass(frozen=True)
class TreeRow:
    """One node of the panel: its py_trees id (as text), name, depth below the root and class."""

    id: str
    name: str
    depth: int
    kind: str


@dataclass(frozen=True)
class TreeLayout:
    """The rows of the panel in pre-order."""

    rows: tuple[TreeRow, ...]

    @classmethod
    def from_root(cls, root: Any) -> TreeLayout:
        """Flatten a py_trees behaviour (the tree's root) in pre-order."""
        rows: list[TreeRow] = []
        for node, depth in _preorder(root, 0):
            rows.append(TreeRow(str(node.id), str(node.name), depth, type(node).__name__))
        return cls(tuple(rows))

    @property
    def ids(self) -> tuple[str, ...]:
        """Row ids in panel order."""
        return tuple(row.id for row in self.rows)

    def to_json(self) -> list[dict[str, Any]]:
        """Plain data for a JSON-lines header."""
        return [{"id": r.id, "name": r.name, "depth": r.depth, "kind": r.kind} for r in self.rows]

    @classmethod
    def from_json(cls, data: Any) -> TreeLayout:
        """Rebuild a layout from `to_json` data; bad rows raise TreeLayoutError naming them."""
        if not isinstance(data, list) or not data:
            raise TreeLayoutError(f"tree rows must be a non-empty list, got {type(data).__name__}")
        rows = []
        for index, item in enumerate(data):
            if not isinstance(item, dict):
                raise TreeLayoutError(f"rows[{index}]: expected a mapping, got {item!r}")
            try:
                node_id, name, depth = item["id"], item["name"], item["depth"]
            except KeyError as missing:
                raise TreeLayoutError(f"rows[{index}]: missing field {missing}") from None
            kind = item.get("kind", "Behaviour")
            if not isinstance(node_id, str) or not isinstance(name, str):
                raise TreeLayoutError(f"rows[{index}]: id and name must be text")
            if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
                raise TreeLayoutError(f"rows[{index}].depth: expected a whole number >= 0")
            if not isinstance(kind, str):
                raise TreeLayoutError(f"rows[{index}].kind: expected text, got {kind!r}")
            rows.append(TreeRow(node_id, name, depth, kind))
        if len({r.id for r in rows}) != len(rows):
            raise TreeLayoutError("tree rows: node ids must be unique")
        return cls(tuple(rows))


def _preorder(node: Any, depth: int) -> Iterator[tuple[Any, int]]:
    yield node, depth
    for child in getattr(node, "children", ()) or ():
        yield from _preorder(child, depth + 1)


def normalise_status(value: Any) -> str:
    """A py_trees Status, its name or a one-letter code -> one of STATUSES ('RUNNING', ...)."""
    text = getattr(value, "value", value)
    if value is None:
        return "INVALID"
    if not isinstance(text, str):
        raise ValueError(f"not a node status: {value!r}")
    upper = text.strip().upper()
    upper = _ALIASES.get(upper, upper)
    if upper not in STATUSES:
        raise ValueError(f"not a node status: {value!r}; expected one of {', '.join(STATUSES)}")
    return upper


def statuses_from_root(root: Any) -> dict[str, str]:
    """The current status of every node under a py_trees root, by node id (text)."""
    return {str(node.id): node.status.value for node in root.iterate()}


def resolve_statuses(layout: TreeLayout, statuses: Mapping[Any, Any]) -> dict[str, str]:
    """Map statuses keyed by node id (UUID or text) or by node name onto the layout's row ids.

    Names are matched when an id is not known (names need not be unique; every row with that
    name takes the status). Unknown keys are ignored: the panel shows the tree it was built for.
    """
    ids = set(layout.ids)
    by_name: dict[str, list[str]] = {}
    for row in layout.rows:
        by_name.setdefault(row.name, []).append(row.id)
    result: dict[str, str] = {}
    for key, status in statuses.items():
        text = str(key)
        value = normalise_status(status)
        if text in ids:
            result[text] = value
        else:
            for row_id in by_name.get(text, ()):
                result.setdefault(row_id, value)
    return result


def render_label(text: str, width_px: int = 512, height_px: int = 40) -> bytes:
    """A PNG of `text` in black on a transparent background (RGBA), left aligned, for a label.

    Text too long for the width is first drawn smaller (down to 60 %), then cut with "..".
    """
    import cv2

    mask = np.zeros((height_px, width_px), dtype=np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    scale = height_px / 42.0
    thickness = max(1, round(height_px / 20))
    margin = height_px // 4
    label = text
    (w, h), _ = cv2.getTextSize(label, font, scale, thickness)
    while w > width_px - 2 * margin and scale > 0.6 * height_px / 42.0:
        scale *= 0.92
        (w, h), _ = cv2.getTextSize(label, font, scale, thickness)
    while w > width_px - 2 * margin and len(label) > 1:
        label = label[:-1]
        (w, h), _ = cv2.getTextSize(label + "..", font, scale, thickness)
    if label != text:
        label += ".."
    y = (height_px + h) // 2
    cv2.putText(mask, label, (margin, y), font, scale, 255, thickness, cv2.LINE_AA)
    image = np.zeros((height_px, width_px, 4), dtype=np.uint8)
    image[..., 3] = mask
    ok, png = cv2.imencode(".png", image)
    if not ok:
        raise RuntimeError(f"could not encode the label image for {text!r}")
    return png.tobytes()
