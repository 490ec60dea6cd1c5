"""The simulated work cell: a table, objects on it, sorting bins and an optional calibration board.

World frame = robot base frame (m), z up, the table top is z = 0. Object state is plain and
mutable so skills can move objects: `position_m` (x, y on the table), `velocity_m_s`, `held`.
The camera renderer skips held objects; `World.step` moves the free ones.
"""

from __future__ import annotations

import math

import msgspec
import numpy as np

from arborist.vision.board import Checkerboard

__all__ = ["Bin", "Checkerboard", "Region", "Table", "World", "WorldError", "WorldObject"]

SHAPES = ("cube", "cylinder")


class WorldError(ValueError):
    """A world is invalid or cannot be built; messages from files name file:line:col and field."""


class Region(msgspec.Struct, frozen=True):
    """An axis-aligned rectangle on the table, x_m = (lo, hi), y_m = (lo, hi), metres."""

    x_m: tuple[float, float]
    y_m: tuple[float, float]

    def __post_init__(self) -> None:
        if not (self.x_m[0] < self.x_m[1] and self.y_m[0] < self.y_m[1]):
            raise WorldError(f"region needs lo < hi on both axes, got x {self.x_m}, y {self.y_m}")

    def contains(self, xy: np.ndarray, margin_m: float = 0.0) -> bool:
        """Whether point (x, y) lies inside, at least `margin_m` from every edge."""
        x, y = float(xy[0]), float(xy[1])
        return (
            self.x_m[0] + margin_m <= x <= self.x_m[1] - margin_m
            and self.y_m[0] + margin_m <= y <= self.y_m[1] - margin_m
        )

    def shrunk(self, margin_m: float) -> Region:
        """The region with `margin_m` removed from each side."""
        return Region(
            (self.x_m[0] + margin_m, self.x_m[1] - margin_m),
            (self.y_m[0] + margin_m, self.y_m[1] - margin_m),
        )


class WorldObject(msgspec.Struct):
    """A graspable object: a cube (size_m = edge) or an upright cylinder (size_m = diameter)."""

    name: str
    colour: str
    mass_kg: float
    shape: str
    size_m: float
    height_m: float
    position_m: np.ndarray
    yaw_rad: float = 0.0
    velocity_m_s: np.ndarray = msgspec.field(default_factory=lambda: np.zeros(2))
    rgb: tuple[int, int, int] | None = None
    held: bool = False
    state: str = "table"
    """Where the object is: table, held, in_bin, dropped (fell off the gripper) or removed."""
    bin: str | None = None
    """The bin it lies in when state is in_bin."""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise WorldError(
                f"object '{self.name}': shape must be one of {SHAPES}, got {self.shape!r}"
            )
        if not (self.size_m > 0 and self.height_m > 0 and self.mass_kg > 0):
            raise WorldError(f"object '{self.name}': size, height and mass must be > 0")
        self.position_m = np.array(self.position_m, dtype=float).reshape(2)
        self.velocity_m_s = np.array(self.velocity_m_s, dtype=float).reshape(2)

    @property
    def radius_m(self) -> float:
        """Radius of the footprint's bounding circle, m."""
        return self.size_m / 2 * (math.sqrt(2.0) if self.shape == "cube" else 1.0)

    @property
    def grasp_point_m(self) -> np.ndarray:
        """Where the gripper closes: the footprint centre at half the object's height, m."""
        return np.array([self.position_m[0], self.position_m[1], self.height_m / 2])

    @property
    def moving(self) -> bool:
        """Whether the object has a non-zero velocity."""
        return bool(np.any(self.velocity_m_s != 0.0))


class Bin(msgspec.Struct, frozen=True):
    """A sorting bin: footprint centre and size (m), wall height (m), optional sorting labels."""

    name: str
    position_m: tuple[float, float]
    size_m: tuple[float, float]
    height_m: float = 0.04
    colour: str | None = None
    weight: str | None = None

    @property
    def drop_point_m(self) -> np.ndarray:
        """Where to release an object: above the bin centre, just over its walls, m."""
        return np.array([self.position_m[0], self.position_m[1], self.height_m + 0.02])


class Table(msgspec.Struct, frozen=True):
    """The table top: centre (x, y) and size (x, y) in m, and its colour (RGB 0..255)."""

    centre_m: tuple[float, float] = (0.15, 0.0)
    size_m: tuple[float, float] = (0.60, 0.80)
    rgb: tuple[int, int, int] = (205, 200, 190)

    @property
    def region(self) -> Region:
        """The table's extent as a Region."""
        cx, cy = self.centre_m
        hx, hy = self.size_m[0] / 2, self.size_m[1] / 2
        return Region((cx - hx, cx + hx), (cy - hy, cy + hy))


class World(msgspec.Struct):
    """The simulated cell. `objects` is a mutable list; `workspace` is the camera workspace."""

    name: str
    table: Table
    workspace: Region
    objects: list[WorldObject] = msgspec.field(default_factory=list)
    bins: list[Bin] = msgspec.field(default_factory=list)
    checkerboard: Checkerboard | None = None
    source: str = "<memory>"
    time_s: float = 0.0

    def object(self, name: str) -> WorldObject:
        """The object called `name`; KeyError naming the known objects if there is none."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(f"world '{self.name}' has no object '{name}'; objects: {self.names()}")

    def names(self) -> list[str]:
        """Names of all objects, in order."""
        return [o.name for o in self.objects]

    def visible_objects(self) -> list[WorldObject]:
        """Objects a camera can see: every object not held by the gripper nor removed."""
        return [o for o in self.objects if not o.held and o.state != "removed"]

    def step(self, dt_s: float) -> None:
        """Advance time by dt_s: free objects move with their velocity, bouncing off the workspace.

        A moving object reflects its velocity at the workspace edges (a tray or conveyor loop), so a
        moving scene stays in the camera's view.
        """
        if not (dt_s >= 0 and math.isfinite(dt_s)):
            raise WorldError(f"step: dt_s must be finite and >= 0, got {dt_s}")
        for obj in self.objects:
            if obj.held or not obj.moving:
                continue
            inner = self.workspace.shrunk(obj.radius_m)
            obj.position_m = obj.position_m + obj.velocity_m_s * dt_s
            for axis, (lo, hi) in enumerate((inner.x_m, inner.y_m)):
                if lo >= hi:
                    continue
                if obj.position_m[axis] < lo:
                    obj.position_m[axis] = 2 * lo - obj.position_m[axis]
                    obj.velocity_m_s[axis] = abs(obj.velocity_m_s[axis])
                elif obj.position_m[axis] > hi:
                    obj.position_m[axis] = 2 * hi - obj.position_m[axis]
                    obj.velocity_m_s[axis] = -abs(obj.velocity_m_s[axis])
        self.time_s += dt_s
