"""Scripting the simulated work cell from a test: objects, weights and world faults.

The mission's `world:` section builds the World and, on sim and mock, the `Cell` that couples it
to the arm (arborist.world.cell). The faults here are the cell's own scripted faults, the same a
world file's `faults:` list declares, added from Python so one world file serves many tests:

    h.world_script.slip("yellow-light")                  # drops out of the gripper when lifted
    h.world_script.nudge("green-heavy", offset_m=(0.03, 0))   # moved as the arm comes down
    h.world_script.set_mass("blue-light", mass_g=400)    # now weighs as heavy

Object names are the world file's; positions are metres in the robot frame, masses grams.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["WorldScript"]


def _finite_pair(name: str, value: Any) -> tuple[float, float]:
    pair = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
    if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
        raise ValueError(f"{name}: expected two finite numbers (x, y) in m, got {value!r}")
    return pair  # type: ignore[return-value]


class WorldScript:
    """World scripting for one harness; `context` is the run context (resources world, cell)."""

    def __init__(self, context: Any, start_s: float):
        self._context = context
        self._start_s = start_s

    @property
    def world(self) -> Any:
        """The run's World; LookupError if the mission has no `world:` section."""
        world = self._context.resources.get("world")
        if world is None:
            raise LookupError(
                "this mission has no simulated world (no 'world:' section built a 'world' "
                "resource); add `world: <file>` to the mission or pass world= to the harness"
            )
        return world

    @property
    def cell(self) -> Any:
        """The Cell coupling world and arm; LookupError when there is none (e.g. on hid)."""
        cell = self._context.resources.get("cell")
        if cell is None:
            self.world  # noqa: B018 - raises the clearer error when there is no world at all
            raise LookupError("the world is not coupled to the arm (no 'cell' resource)")
        return cell

    def object(self, name: str) -> Any:
        """The world object called `name`; KeyError naming the objects there are."""
        return self.world.object(name)

    @property
    def events(self) -> list[Any]:
        """What happened in the cell so far (CellEvent: time_s, kind, object, detail)."""
        return list(self.cell.events)

    # ------------------------------------------------------------------ objects
    def move_object(self, name: str, position_m: Any) -> None:
        """Put object `name` at (x, y) m on the table now (it must not be in the gripper)."""
        obj = self.object(name)
        if obj.held:
            raise ValueError(f"object '{name}' is in the gripper; script a slip to drop it")
        obj.position_m = np.array(_finite_pair("position_m", position_m))

    def set_mass(self, name: str, mass_g: float) -> None:
        """Give object `name` a new mass, g (before it is picked up)."""
        if not (isinstance(mass_g, int | float) and math.isfinite(mass_g) and mass_g > 0):
            raise ValueError(f"mass_g: expected a finite mass > 0 g, got {mass_g!r}")
        obj = self.object(name)
        if obj.held:
            raise ValueError(f"object '{name}' is already in the gripper; set its mass before")
        obj.mass_kg = float(mass_g) / 1000.0

    # ------------------------------------------------------------------ faults
    def _add(self, name: str, kind: str, when: str, **fields: Any) -> Any:
        from arborist.world.cell import Fault

        self.object(name)  # KeyError naming the objects if there is no such object
        times = fields.pop("times", 1)
        if isinstance(times, bool) or not isinstance(times, int) or times < 1:
            raise ValueError(f"times: expected a whole number >= 1, got {times!r}")
        fault = Fault(name, kind, when, times=times, **fields)
        self.cell.faults.append(fault)
        return fault

    def slip(self, name: str, *, height_m: float = 0.02, times: int = 1) -> Any:
        """Object `name` slips out of the gripper once lifted `height_m` above its grasp."""
        if not height_m > 0:
            raise ValueError(f"height_m: expected > 0 m, got {height_m!r}")
        return self._add(name, "slip", "lift", height_m=float(height_m), times=times)

    def nudge(self, name: str, offset_m: Any, *, within_m: float = 0.05, times: int = 1) -> Any:
        """Object `name` is moved by offset_m (dx, dy) when the tool comes within `within_m` of
        it: the grasp closes on nothing (a missed grasp)."""
        if not within_m > 0:
            raise ValueError(f"within_m: expected > 0 m, got {within_m!r}")
        offset = _finite_pair("offset_m", offset_m)
        return self._add(name, "nudge", "approach", offset_m=offset, within_m=within_m, times=times)

    def remove(self, name: str, *, when: str = "approach", within_m: float = 0.05) -> Any:
        """Object `name` is taken off the table (the camera no longer sees it): when the tool
        comes within `within_m` of it (`when="approach"`), or at the next cell update ("now")."""
        if when == "now":
            return self._add(name, "remove", "at_time", at_s=0.0)
        if when != "approach":
            raise ValueError(f"when: expected 'approach' or 'now', got {when!r}")
        if not within_m > 0:
            raise ValueError(f"within_m: expected > 0 m, got {within_m!r}")
        return self._add(name, "remove", "approach", within_m=within_m)

    def push(self, name: str, to_m: Any, *, at_s: float | None = None) -> Any:
        """Object `name` is pushed to (x, y) m: at the next cell update, or at robot time at_s
        since the run started (e.g. out of the arm's reach after it was seen)."""
        target = _finite_pair("to_m", to_m)
        if at_s is None:
            return self._add(name, "push", "at_time", to_m=target, at_s=0.0)
        if not (isinstance(at_s, int | float) and math.isfinite(at_s) and at_s >= 0):
            raise ValueError(f"at_s: expected a finite time >= 0 s, got {at_s!r}")
        return self._add(name, "push", "at_time", to_m=target, at_s=self._start_s + float(at_s))
