"""The `world:` mission section: the work cell's world file, and on sim/mock the cell physics.

    world: worlds/default.yaml        # relative to the mission; `arborist run --world` overrides

The file is a world file (arborist.world) with an optional `faults:` list
(arborist.world.cell.parse_faults). At run start the world is loaded with the run's seed and
becomes `context.resource("world")`; on a device with a simulated plant (sim, mock) a
`Cell` couples it to the arm (`context.resources["cell"]`), updated before every tick.
The sorting rules' bins are checked against the world's bins.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from arborist.mission import Scope, Section
from arborist.world.cell import Cell, load_cell_world
from arborist.world.model import World, WorldError

__all__ = ["WORLD", "build_world", "check_world"]


def check_world(value: Any, scope: Scope) -> None:
    """The world file must exist and load (errors carry the world file's line and field)."""
    if not isinstance(value, str) or not value.strip():
        scope.error(f"world: expected a path to a world file, got {value!r}")
        return
    path = Path(value)
    if not path.is_file():
        what = "not a regular file" if path.exists() else "no such file"
        scope.error(f"world: {what}: {path}")
        return
    try:
        load_cell_world(path)
    except WorldError as error:
        scope.error(f"world: {error}")


def build_world(value: str, context: Any) -> World:
    """Load the world for this run's seed; attach the simulated cell when the robot has a plant."""
    world, faults = load_cell_world(value, seed=context.seed)
    sorting = context.resources.get("sorting")
    if sorting is not None:
        sorting.check_bins([b.name for b in world.bins], f"world '{world.name}' ({value})")
    robot = context.robot
    if robot is not None and getattr(robot, "plant", None) is not None:
        cell = Cell(
            world,
            robot,
            context.arm,
            max_opening_m=context.description.gripper.max_opening_m,
            faults=faults,
        )
        context.resources["cell"] = cell
        context.tick_hooks.append(cell.update)
    elif faults:
        context.log(f"world {world.name}: {len(faults)} scripted fault(s) ignored on real hardware")
    return world


WORLD = Section(
    "world",
    "the work cell's world file (table, objects, bins, scripted faults)",
    validate=check_world,
    build=build_world,
    schema={"type": "string"},
)
