"""Reading a mission's per-tick snapshot for the view and the tree recorder.

The mission engine hands tick observers one snapshot per tick. This module is the one place that
knows which fields the view reads from it, so both the live view and the recorder accept the same
shapes: an object with attributes or a mapping, with robot time (`time_s` / `t` / `now`), the robot
status (`status` / `robot_status` / `robot`, carrying `.q` in rad and `.gripper_opening` 0..1), the
py_trees root (`root` / `tree`) and node statuses (`statuses` / `node_statuses`, by id or name).
A mission's TickSnapshot also carries `changes` (node number, status) and `index` (the run's
TreeIndex); then the whole-tree `statuses` are not read, so reading costs what changed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SnapshotView:
    """The parts of a tick snapshot the view uses; None where the snapshot has no such field."""

    time_s: float | None
    q_rad: np.ndarray | None
    gripper_opening: float | None
    root: Any
    statuses: Mapping[Any, Any] | None
    changes: list[tuple[int, Any]] | None = None
    index: Any = None


def _field(obj: Any, *names: str) -> Any:
    if isinstance(obj, Mapping):
        for name in names:
            if name in obj:
                return obj[name]
        return None
    for name in names:
        value = getattr(obj, name, _MISSING)
        if value is not _MISSING:
            return value
    return None


_MISSING = object()


def read_snapshot(snapshot: Any) -> SnapshotView:
    """Pick robot time, joint angles, gripper opening, tree root and statuses from a snapshot."""
    time_s = _field(snapshot, "time_s", "t", "now", "robot_time_s")
    status = _field(snapshot, "status", "robot_status", "robot")
    if callable(status) and not hasattr(status, "q"):
        status = status()
    q = _field(status, "q", "q_rad") if status is not None else None
    if q is None:
        q = _field(snapshot, "q", "q_rad")
    opening = _field(status, "gripper_opening") if status is not None else None
    root = _field(snapshot, "root", "tree")
    if root is not None and not hasattr(root, "iterate"):
        root = getattr(root, "root", None)
    changes = getattr(snapshot, "changes", None) if not isinstance(snapshot, Mapping) else None
    index = getattr(snapshot, "index", None) if changes is not None else None
    if changes is not None and index is not None:
        statuses = None  # the whole tree is not needed: the changes say what moved
    else:
        changes = index = None
        statuses = _field(snapshot, "statuses", "node_statuses")
        if statuses is not None and not isinstance(statuses, Mapping):
            statuses = None
    return SnapshotView(
        time_s=float(time_s) if isinstance(time_s, int | float) else None,
        q_rad=None if q is None else np.asarray(q, dtype=float),
        gripper_opening=float(opening) if isinstance(opening, int | float) else None,
        root=root,
        statuses=statuses,
        changes=changes,
        index=index,
    )
