"""World YAML files (missions/worlds/): validated into a World; errors name file:line:col, field.

Objects without `position_m` are placed at random (seeded, spaced, reachable) in the workspace.
Masses are written in grams (`mass_g`) and stored in kg; angles in degrees, stored in rad.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from arborist.robot import RobotDescription
from arborist.vision.errors import CalibrationError
from arborist.world.model import (
    SHAPES,
    Bin,
    Checkerboard,
    Region,
    Table,
    World,
    WorldError,
    WorldObject,
)
from arborist.world.placement import Reachable, arm_reachable, place_objects
from arborist.yamlsource import (
    FINITE_NUMBER_MESSAGES,
    FieldReader,
    Locations,
    YamlSyntaxError,
    load_yaml,
    parse_yaml,
)

_TOP = {"name", "description", "table", "workspace", "objects", "bins", "checkerboard", "placement"}
_OBJECT = {"name", "colour", "mass_g", "shape", "size_m", "height_m", "position_m", "yaw_deg",
           "velocity_m_s", "rgb"}  # fmt: skip
_BIN = {"name", "position_m", "size_m", "height_m", "colour", "weight"}


class _Fields(FieldReader[WorldError]):
    """World-file fields; adds RGB colours and (low, high) ranges."""

    def __init__(self, locations: Locations) -> None:
        super().__init__(locations, WorldError, messages=FINITE_NUMBER_MESSAGES)

    def rgb(self, data: dict, path: tuple, key: str, default: Any) -> Any:
        """Three numbers 0..255 as an int tuple, or `default` when the key is absent."""
        value = self.vector(data, path, key, 3, None)
        if value is None:
            return default
        if any(not 0 <= v <= 255 for v in value):
            raise self.fail((*path, key), f"RGB values must be 0..255, got {list(value)}")
        return tuple(int(v) for v in value)

    def range_(self, data: dict, path: tuple, key: str) -> tuple[float, float]:
        """Two numbers, low strictly below high."""
        lo, hi = self.vector(data, path, key, 2)
        if not lo < hi:
            raise self.fail((*path, key), f"low {lo} must be below high {hi}")
        return lo, hi


@functools.cache
def _gripper_opening_m() -> float:
    """The shipped arm's widest gripper opening, m (read once: a world checks every object)."""
    return RobotDescription.default().gripper.max_opening_m


def _object(f: _Fields, data: Any, path: tuple, index: int) -> tuple[WorldObject, bool]:
    f.mapping(data, path, _OBJECT)
    colour = f.text(data, path, "colour")
    shape = f.text(data, path, "shape", "cube")
    if shape not in SHAPES:
        raise f.fail((*path, "shape"), f"expected one of {', '.join(SHAPES)}, got {shape!r}")
    position = f.vector(data, path, "position_m", 2, None)
    size = f.number(data, path, "size_m", positive=True)
    gripper = _gripper_opening_m()
    if size > gripper:
        raise f.fail((*path, "size_m"), f"{size} m is wider than the gripper opens ({gripper} m)")
    obj = WorldObject(
        name=f.text(data, path, "name", f"{colour}-{index}"),
        colour=colour,
        mass_kg=f.number(data, path, "mass_g", positive=True) / 1000.0,
        shape=shape,
        size_m=size,
        height_m=f.number(data, path, "height_m", positive=True),
        position_m=np.zeros(2) if position is None else np.array(position),
        yaw_rad=math.radians(f.number(data, path, "yaw_deg", default=0.0)),
        velocity_m_s=np.array(f.vector(data, path, "velocity_m_s", 2, (0.0, 0.0))),
        rgb=f.rgb(data, path, "rgb", None),
    )
    return obj, position is not None


def parse_world(
    data: Any, locations: Locations, *, seed: int | None = None, reachable: Reachable | None = None
) -> World:
    """Validate parsed YAML as a world; `seed` overrides the file's placement seed."""
    f = _Fields(locations)
    f.mapping(data, (), _TOP)
    table_data = f.mapping(data.get("table", {}), ("table",), {"centre_m", "size_m", "rgb"})
    default = Table()
    table = Table(
        f.vector(table_data, ("table",), "centre_m", 2, default.centre_m),
        f.vector(table_data, ("table",), "size_m", 2, default.size_m),
        f.rgb(table_data, ("table",), "rgb", default.rgb),
    )
    if min(table.size_m) <= 0:
        raise f.fail(("table", "size_m"), f"must be positive, got {list(table.size_m)}")
    if "workspace" not in data:
        raise f.fail((), "missing field 'workspace' (the camera workspace: x_m, y_m)")
    ws = f.mapping(data["workspace"], ("workspace",), {"x_m", "y_m"})
    workspace = Region(f.range_(ws, ("workspace",), "x_m"), f.range_(ws, ("workspace",), "y_m"))
    placement = f.mapping(data.get("placement", {}), ("placement",), {"seed", "min_spacing_m"})
    file_seed = placement.get("seed", 0)
    if isinstance(file_seed, bool) or not isinstance(file_seed, int) or file_seed < 0:
        raise f.fail(("placement", "seed"), f"expected a whole number >= 0, got {file_seed!r}")
    spacing = f.number(placement, ("placement",), "min_spacing_m", positive=True, default=0.05)

    objects_data = data.get("objects", [])
    if not isinstance(objects_data, list):
        raise f.fail(("objects",), "expected a list of objects")
    objects, fixed, free = [], [], []
    for i, item in enumerate(objects_data):
        obj, has_position = _object(f, item, ("objects", i), i)
        objects.append(obj)
        (fixed if has_position else free).append((i, obj))
    names = [o.name for o in objects]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise f.fail(("objects", i, "name"), f"duplicate object name '{name}'")
    check = reachable if reachable is not None else (arm_reachable() if objects else None)
    for i, obj in fixed:
        if not workspace.contains(obj.position_m, obj.radius_m):
            raise f.fail(("objects", i, "position_m"), "object is not wholly inside the workspace")
        if not check(obj.grasp_point_m):
            raise f.fail(("objects", i, "position_m"), "the arm cannot reach this object")
    if free:
        place_objects(
            [o for _, o in free], workspace, seed=file_seed if seed is None else seed,
            min_spacing_m=spacing, reachable=check, fixed=[o for _, o in fixed],
        )  # fmt: skip

    bins_data = data.get("bins", [])
    if not isinstance(bins_data, list):
        raise f.fail(("bins",), "expected a list of bins")
    bins = []
    for i, item in enumerate(bins_data):
        path = ("bins", i)
        f.mapping(item, path, _BIN)
        bins.append(
            Bin(
                name=f.text(item, path, "name", f"bin-{i}"),
                position_m=f.vector(item, path, "position_m", 2),
                size_m=f.vector(item, path, "size_m", 2),
                height_m=f.number(item, path, "height_m", positive=True, default=0.04),
                colour=f.text(item, path, "colour", None),
                weight=f.text(item, path, "weight", None),
            )
        )
    board = None
    if "checkerboard" in data:
        path = ("checkerboard",)
        b = f.mapping(
            data["checkerboard"], path, {"columns", "rows", "square_m", "origin_m", "yaw_deg"}
        )
        try:
            board = Checkerboard(
                f.whole(b, path, "columns"), f.whole(b, path, "rows"),
                f.number(b, path, "square_m", positive=True), f.vector(b, path, "origin_m", 2),
                math.radians(f.number(b, path, "yaw_deg", default=0.0)),
            )  # fmt: skip
        except CalibrationError as error:
            raise f.fail(path, str(error)) from None
    return World(
        name=f.text(data, (), "name", Path(locations.file).stem),
        table=table,
        workspace=workspace,
        objects=objects,
        bins=bins,
        checkerboard=board,
        source=locations.file,
    )


def _parse(text_or_path, file, seed, reachable) -> World:
    try:
        data, locations = (
            load_yaml(file) if text_or_path is None else parse_yaml(text_or_path, file)
        )
    except (YamlSyntaxError, FileNotFoundError) as error:
        raise WorldError(str(error)) from None
    except yaml.YAMLError as error:  # e.g. a ReaderError (control character) raised before parsing
        raise WorldError(f"{_reader_mark(error, text_or_path, file)}: {error}") from None
    if data is None:
        raise WorldError(f"{file}:1:1: the world file is empty")
    try:
        return parse_world(data, locations, seed=seed, reachable=reachable)
    except WorldError as error:
        if str(error).startswith(str(file)):
            raise
        raise WorldError(f"{locations.of(())}: {error}") from None


def _reader_mark(error: yaml.YAMLError, text: str | None, file: str) -> str:
    position = getattr(error, "position", None)
    if text is None:
        try:
            text = Path(file).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            text = None
    if text is None or not isinstance(position, int):
        return f"{file}:1:1"
    before = text[:position]
    return f"{file}:{before.count(chr(10)) + 1}:{position - before.rfind(chr(10))}"


def load_world(
    path: str | Path, *, seed: int | None = None, reachable: Reachable | None = None
) -> World:
    """Read a world file; `seed` (e.g. `arborist run --seed`) overrides its placement seed."""
    return _parse(None, str(path), seed, reachable)


def world_from_text(
    text: str,
    file: str = "<string>",
    *,
    seed: int | None = None,
    reachable: Reachable | None = None,
) -> World:
    """Parse world YAML from text (tests, generated worlds)."""
    return _parse(text, file, seed, reachable)
