"""What the live view draws besides the arm: table, objects, bins, camera and detections.

Plain frozen records in SI units in the robot base frame (z up, table top at z = 0), so the view
does not depend on how the simulated world or the vision code store them; `from_world` and the
other adapters read the world and camera objects of arborist.world / arborist.vision.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

Colour = str | tuple[float, float, float]

#: the kinds of state a live-view frame may carry, in the order the scene applies them
STATE_KINDS = (
    "table",
    "layout",
    "robot",
    "statuses",
    "bins",
    "objects",
    "camera",
    "detections",
    "trajectory",
)


@dataclass(frozen=True)
class TableState:
    """The table: its top is the plane z = 0; centre (x, y) and size (x, y extent) in m."""

    centre_m: tuple[float, float] = (0.20, 0.0)
    size_m: tuple[float, float] = (0.60, 0.80)
    thickness_m: float = 0.02


@dataclass(frozen=True)
class ObjectState:
    """An object on the table (or in the gripper when `held`): base centre at (x, y, z_m)."""

    id: str
    colour: Colour
    x_m: float
    y_m: float
    size_m: float = 0.03
    height_m: float = 0.03
    shape: str = "cube"
    z_m: float = 0.0
    held: bool = False


@dataclass(frozen=True)
class BinState:
    """A bin on the table: centre (x, y) in m, footprint (x, y extent) in m, wall height in m."""

    name: str
    colour: Colour
    x_m: float
    y_m: float
    size_m: tuple[float, float] = (0.08, 0.08)
    height_m: float = 0.03


@dataclass(frozen=True)
class CameraState:
    """A pinhole camera: pose of the camera in the base frame (OpenCV axes: z forward, y down)."""

    pose: np.ndarray  # (4, 4) base <- camera
    matrix: np.ndarray  # (3, 3) intrinsics, px
    width_px: int
    height_px: int


@dataclass(frozen=True)
class Detection:
    """An object the vision code found, at a position in the base frame (m)."""

    position_m: tuple[float, float, float]
    colour: Colour = "white"


def frustum_segments(camera: CameraState, far_m: float = 1.5) -> np.ndarray:
    """Line segments (2k, 3) of the camera's view pyramid, cut where its edges meet the table.

    Each corner ray of the image is followed from the optical centre to the plane z = 0 (or to
    far_m when it points away from the table); the segments are the 4 edges and the footprint.
    """
    k_inv = np.linalg.inv(np.asarray(camera.matrix, dtype=float))
    w, h = camera.width_px, camera.height_px
    corners_px = np.array([[0, 0, 1], [w, 0, 1], [w, h, 1], [0, h, 1]], dtype=float)
    rays_cam = corners_px @ k_inv.T
    pose = np.asarray(camera.pose, dtype=float)
    origin = pose[:3, 3]
    rays = rays_cam @ pose[:3, :3].T
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    ends = []
    for ray in rays:
        if ray[2] < -1e-9:
            distance = min(-origin[2] / ray[2], far_m)
        else:
            distance = far_m
        ends.append(origin + distance * ray)
    segments = []
    for i in range(4):
        segments += [origin, ends[i], ends[i], ends[(i + 1) % 4]]
    return np.array(segments)


def _get(obj: Any, *names: str, default: Any = None) -> Any:
    for name in names:
        if isinstance(obj, dict) and name in obj:
            return obj[name]
        if hasattr(obj, name):
            return getattr(obj, name)
    return default


def object_from(item: Any, index: int) -> ObjectState:
    """An ObjectState from a world object (attributes or a mapping; position as (x, y[, z]))."""
    position = _get(item, "position_m", "position", "xy_m", "xy")
    if position is None:
        raise ValueError(f"object {index}: no position")
    pos = [float(v) for v in np.asarray(position, dtype=float).ravel()]
    size = _get(item, "size_m", "size", default=0.03)
    size_arr = np.atleast_1d(np.asarray(size, dtype=float))
    height = _get(item, "height_m", "height", default=None)
    height_m = float(height) if height is not None else float(size_arr[-1])
    z = pos[2] if len(pos) > 2 else 0.0
    return ObjectState(
        id=str(_get(item, "id", "name", default=index)),
        colour=_get(item, "rgb", default=None) or _get(item, "colour", "color", default="grey"),
        x_m=pos[0],
        y_m=pos[1],
        size_m=float(size_arr[0]),
        height_m=height_m,
        shape=str(_get(item, "shape", default="cube")),
        z_m=z,
        held=bool(_get(item, "held", default=False)),
    )


def bin_from(item: Any, index: int) -> BinState:
    """A BinState from a world bin (attributes or a mapping)."""
    position = _get(item, "position_m", "position", "xy_m", "xy")
    if position is None:
        raise ValueError(f"bin {index}: no position")
    pos = [float(v) for v in np.asarray(position, dtype=float).ravel()]
    size = np.atleast_1d(np.asarray(_get(item, "size_m", "size", default=0.08), dtype=float))
    footprint = (float(size[0]), float(size[1] if size.size > 1 else size[0]))
    return BinState(
        name=str(_get(item, "name", "id", default=index)),
        colour=_get(item, "colour", "color", default=None) or "grey",
        x_m=pos[0],
        y_m=pos[1],
        size_m=footprint,
        height_m=float(_get(item, "height_m", "wall_height_m", default=0.03)),
    )


def objects_from(items: Iterable[Any]) -> tuple[ObjectState, ...]:
    """ObjectStates from any iterable of world objects."""
    return tuple(
        item if isinstance(item, ObjectState) else object_from(item, i)
        for i, item in enumerate(items)
    )


def bins_from(items: Iterable[Any]) -> tuple[BinState, ...]:
    """BinStates from any iterable of world bins."""
    return tuple(
        item if isinstance(item, BinState) else bin_from(item, i) for i, item in enumerate(items)
    )


def table_from(table: Any) -> TableState:
    """A TableState from a world table (centre_m, size_m)."""
    if isinstance(table, TableState):
        return table
    centre = tuple(float(v) for v in _get(table, "centre_m", "center_m", default=(0.2, 0.0)))
    size = tuple(float(v) for v in _get(table, "size_m", default=(0.6, 0.8)))
    return TableState((centre[0], centre[1]), (size[0], size[1]))


def camera_from(camera: Any) -> CameraState:
    """A CameraState from a pinhole camera with world->camera `rotation` and `translation_m`."""
    if isinstance(camera, CameraState):
        return camera
    rotation = np.asarray(camera.rotation, dtype=float)
    translation_m = np.asarray(camera.translation_m, dtype=float).reshape(3)
    pose = np.eye(4)
    pose[:3, :3] = rotation.T
    pose[:3, 3] = -rotation.T @ translation_m
    return CameraState(pose, np.asarray(camera.matrix, float), camera.width_px, camera.height_px)
