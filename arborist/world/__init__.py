"""arborist.world: the simulated work cell (table, objects, bins, calibration board) and its camera.

Load a world with `load_world(path, seed=...)`; render it with `SimCamera(world, camera)`; move
objects with `World.step(dt_s)`. Object state (`position_m`, `velocity_m_s`, `held`) is mutable.
"""

from arborist.world.camera_file import default_camera_path, load_sim_camera
from arborist.world.loader import load_world, parse_world, world_from_text
from arborist.world.model import Bin, Checkerboard, Region, Table, World, WorldError, WorldObject
from arborist.world.placement import arm_reachable, place_objects
from arborist.world.render import PALETTE_RGB, RenderSettings, SimCamera

WORLDS_DIR = default_camera_path().parents[1] / "worlds"
"""missions/worlds/, where the shipped worlds live."""

__all__ = [
    "PALETTE_RGB",
    "WORLDS_DIR",
    "Bin",
    "Checkerboard",
    "Region",
    "RenderSettings",
    "SimCamera",
    "Table",
    "World",
    "WorldError",
    "WorldObject",
    "arm_reachable",
    "default_camera_path",
    "load_sim_camera",
    "load_world",
    "parse_world",
    "place_objects",
    "world_from_text",
]
