"""The simulated world in the arm's hands: grasping, carrying, releasing, and scripted faults.

A `Cell` couples a `World` to a connected sim or mock `Robot`. Call `update()` once per tick
(the mission engine does, through `context.tick_hooks`): it moves the world on to the robot's
clock, and

- when the gripper closes past an object's width with the tool between its jaws (within
  `(max_opening - width) / 2` horizontally and half the object's height vertically), the object
  is attached: `held`, state "held", and its mass becomes the plant's payload;
- a held object follows the tool and blocks the jaw at its width (on the sim the plant's
  `set_gripper_obstruction`, so the firmware reports it; elsewhere `jaw_opening` emulates it);
- when the gripper opens, the object is released where the tool is: above a bin it lands in
  the bin (state "in_bin"), otherwise on the table (state "dropped").

World files may script faults (`faults:` list, see `parse_faults`) so that every failure path of
a mission can be shown: an object that slips after it is lifted, one nudged as the arm comes
down on it, one taken away, one pushed out of reach.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from arborist.world.loader import parse_world
from arborist.world.model import Bin, World, WorldError, WorldObject
from arborist.world.placement import Reachable
from arborist.yamlsource import Locations, YamlSyntaxError, load_yaml, number_text_hint

__all__ = ["FAULT_KINDS", "Cell", "CellEvent", "Fault", "load_cell_world", "parse_faults"]

FAULT_KINDS = {
    # kind: (default trigger, required fields)
    "slip": ("lift", ()),
    "nudge": ("approach", ("offset_m",)),
    "remove": ("approach", ()),
    "push": ("start", ("to_m",)),
}
TRIGGERS = ("start", "approach", "lift", "at_time")
_FAULT_FIELDS = {"object", "kind", "when", "within_m", "height_m", "at_s", "times", "offset_m",
                 "to_m"}  # fmt: skip
_RELEASE_MARGIN = 0.05  # jaw opening (fraction) above the object's width that lets it go


class Fault(msgspec.Struct):
    """One scripted fault: `kind` happens to `object` when `when` triggers, `times` times.

    when: "start" (first update), "approach" (the tool coming down on it: within `within_m`
    horizontally and at most `height_m` above its grasp point), "lift" (held, the tool
    `height_m` above where it was grasped), "at_time" (robot time `at_s`).
    nudge moves the object by `offset_m` (dx, dy); push moves it to `to_m` (x, y); remove takes
    it off the table; slip drops it from the gripper.
    """

    object: str
    kind: str
    when: str
    within_m: float = 0.02
    height_m: float = 0.02
    at_s: float = 0.0
    times: int = 1
    offset_m: tuple[float, float] = (0.0, 0.0)
    to_m: tuple[float, float] = (0.0, 0.0)
    fired: int = 0


class CellEvent(msgspec.Struct, frozen=True):
    """Something that happened in the cell: time (s, robot clock), kind, object, detail."""

    time_s: float
    kind: str
    object: str
    detail: dict[str, Any] = msgspec.field(default_factory=dict)


def _number(value: Any, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise WorldError(
            f"{where}: expected a finite number, got {value!r}{number_text_hint(value)}"
        )
    if positive and value <= 0:
        raise WorldError(f"{where}: must be > 0, got {value}")
    return float(value)


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise WorldError(f"{where}: expected [x, y] in m, got {value!r}")
    return (_number(value[0], where), _number(value[1], where))


def parse_faults(data: Any, locations: Locations, world: World) -> list[Fault]:
    """Validate a world file's `faults:` list; WorldError names file:line:col and the field."""
    if data is None:
        return []
    if not isinstance(data, list):
        raise WorldError(f"{locations.of(('faults',))}: faults: expected a list of faults")
    faults = []
    for i, item in enumerate(data):
        path = ("faults", i)

        def at(*sub: str | int, _path: tuple = path, _i: int = i) -> str:
            return f"{locations.of((*_path, *sub))}: faults[{_i}]" + "".join(f".{s}" for s in sub)

        if not isinstance(item, dict):
            raise WorldError(f"{at()}: expected a mapping")
        unknown = sorted(set(item) - _FAULT_FIELDS)
        if unknown:
            known = ", ".join(sorted(_FAULT_FIELDS))
            raise WorldError(f"{at(unknown[0])}: unknown field; expected one of {known}")
        kind = item.get("kind")
        if kind not in FAULT_KINDS:
            raise WorldError(f"{at('kind')}: must be one of {', '.join(FAULT_KINDS)}, got {kind!r}")
        name = item.get("object")
        if name not in world.names():
            raise WorldError(f"{at('object')}: no object {name!r}; objects: {world.names()}")
        default_when, needs = FAULT_KINDS[kind]
        when = item.get("when", default_when)
        if when not in TRIGGERS:
            raise WorldError(f"{at('when')}: must be one of {', '.join(TRIGGERS)}, got {when!r}")
        for key in needs:
            if key not in item:
                raise WorldError(f"{at()}: a {kind} fault needs '{key}'")
        times = item.get("times", 1)
        if isinstance(times, bool) or not isinstance(times, int) or times < 1:
            raise WorldError(f"{at('times')}: expected a whole number >= 1, got {times!r}")
        fault = Fault(name, kind, when, times=times)
        for key in ("within_m", "height_m"):
            if key in item:
                setattr(fault, key, _number(item[key], at(key), positive=True))
        if "at_s" in item:
            fault.at_s = _number(item["at_s"], at("at_s"))
        for key in ("offset_m", "to_m"):
            if key in item:
                setattr(fault, key, _pair(item[key], at(key)))
        faults.append(fault)
    return faults


def load_cell_world(
    path: str | Path, *, seed: int | None = None, reachable: Reachable | None = None
) -> tuple[World, list[Fault]]:
    """A world file with an optional `faults:` list: the World and its scripted faults.

    Plain world files load as with `arborist.world.load_world`; `seed` overrides the placement
    seed; `reachable` replaces the arm's IK as the test of a grasp point (a check that wants
    only the bins passes one that takes every point). Errors are WorldError naming file:line:col.
    """
    try:
        data, locations = load_yaml(path)
    except (YamlSyntaxError, FileNotFoundError, OSError) as error:
        raise WorldError(str(error)) from None
    if not isinstance(data, dict):
        raise WorldError(f"{path}:1:1: a world file is a mapping (workspace:, objects:, ...)")
    data = dict(data)
    faults_data = data.pop("faults", None)
    try:
        world = parse_world(data, locations, seed=seed, reachable=reachable)
    except WorldError as error:
        if str(error).startswith(str(path)):
            raise
        raise WorldError(f"{locations.of(())}: {error}") from None
    return world, parse_faults(faults_data, locations, world)


def bin_under(world: World, xy: np.ndarray) -> Bin | None:
    """The bin whose footprint holds the point (x, y) m, or None."""
    for bin_ in world.bins:
        half_x, half_y = bin_.size_m[0] / 2, bin_.size_m[1] / 2
        if abs(xy[0] - bin_.position_m[0]) <= half_x and abs(xy[1] - bin_.position_m[1]) <= half_y:
            return bin_
    return None


class Cell:
    """The world kept in step with a sim or mock robot; see the module docstring.

    robot: a connected Robot with a `plant` (set_payload, true_state); arm: its kinematics;
    max_opening_m: the gripper's full jaw opening.
    """

    def __init__(
        self,
        world: World,
        robot: Any,
        arm: Any,
        *,
        max_opening_m: float,
        faults: list[Fault] | None = None,
    ) -> None:
        if robot is None or getattr(robot, "plant", None) is None:
            raise WorldError("a simulated cell needs a sim or mock robot (one with a plant)")
        self.world = world
        self.robot = robot
        self.arm = arm
        self.max_opening_m = float(max_opening_m)
        self.faults = list(faults or [])
        self.events: list[CellEvent] = []
        self.held: WorldObject | None = None
        self._grasp_z_m = 0.0
        self._obstruct = getattr(robot.plant, "set_gripper_obstruction", None)
        self._last_s = float(robot.now())
        self._last_opening = self._true_opening()
        self._started = False

    # ------------------------------------------------------------------ sensing the arm
    def _true_q(self) -> np.ndarray:
        state = self.robot.plant.true_state()
        return np.asarray(state["q_rad"], dtype=float)

    def _true_opening(self) -> float:
        return float(self.robot.plant.true_state()["gripper_opening"])

    def tool_m(self) -> np.ndarray:
        """Where the tool (the gripper's centre) truly is, m."""
        return np.asarray(self.arm.fk(self._true_q()), dtype=float).reshape(3)

    def width_fraction(self, obj: WorldObject) -> float:
        """The jaw opening (0..1) at which the jaws touch the object."""
        return min(1.0, obj.size_m / self.max_opening_m)

    def jaw_opening(self, measured: float) -> float:
        """The gripper opening the sensor would report: a held object stops the jaw at its width.

        `measured` is the robot's reported opening (0 closed .. 1 open); on a plant that can
        block its jaw itself (`set_gripper_obstruction`) it is returned unchanged.
        """
        if self.held is None or self._obstruct is not None:
            return float(measured)
        return max(float(measured), self.width_fraction(self.held))

    # ------------------------------------------------------------------ the tick
    def update(self) -> list[CellEvent]:
        """Advance the world to the robot's clock and apply gripper contacts and faults."""
        now = float(self.robot.now())
        before = len(self.events)
        dt = now - self._last_s
        if dt > 0:
            self.world.step(dt)
        self._last_s = now
        tool = self.tool_m()
        opening = self._true_opening()
        self._faults(now, tool)
        if self.held is not None:
            obj = self.held
            obj.position_m = tool[:2].copy()
            if opening > self.width_fraction(obj) + _RELEASE_MARGIN:
                self._release(now, tool, "released")
        elif opening < self._last_opening:
            self._try_attach(now, tool, opening)
        self._last_opening = opening
        self._started = True
        return self.events[before:]

    def _candidates(self) -> list[WorldObject]:
        return [o for o in self.world.objects if o.state in ("table", "dropped") and not o.held]

    def _try_attach(self, now: float, tool: np.ndarray, opening: float) -> None:
        for obj in self._candidates():
            width = self.width_fraction(obj)
            if not (self._last_opening > width - 1e-9 and opening <= width + 1e-9):
                continue
            slack_m = max(0.0, (self.max_opening_m - obj.size_m) / 2)
            off_xy = float(np.hypot(*(tool[:2] - obj.position_m)))
            off_z = abs(float(tool[2]) - obj.height_m / 2)
            if off_xy <= slack_m and off_z <= obj.height_m / 2:
                self._attach(now, obj, tool)
                return

    def _attach(self, now: float, obj: WorldObject, tool: np.ndarray) -> None:
        obj.held, obj.state, obj.bin = True, "held", None
        self.held = obj
        self._grasp_z_m = float(tool[2])
        self.robot.plant.set_payload(obj.mass_kg)
        if self._obstruct is not None:
            self._obstruct(self.width_fraction(obj))
        self.events.append(CellEvent(now, "grasped", obj.name, {"tool_m": tool.tolist()}))

    def _release(self, now: float, tool: np.ndarray, kind: str) -> None:
        obj = self.held
        assert obj is not None
        self.held = None
        obj.held = False
        obj.position_m = tool[:2].copy()
        obj.velocity_m_s = np.zeros(2)
        bin_ = bin_under(self.world, tool)
        if bin_ is not None:
            obj.state, obj.bin = "in_bin", bin_.name
        else:
            obj.state, obj.bin = "dropped", None
        self.robot.plant.set_payload(0.0)
        if self._obstruct is not None:
            self._obstruct(0.0)
        detail = {"released_at_m": tool.tolist(), "bin": obj.bin, "state": obj.state}
        self.events.append(CellEvent(now, kind, obj.name, detail))

    # ------------------------------------------------------------------ faults
    def _faults(self, now: float, tool: np.ndarray) -> None:
        for fault in self.faults:
            if fault.fired >= fault.times:
                continue
            obj = self.world.object(fault.object)
            if self._triggered(fault, obj, now, tool):
                fault.fired += 1
                self._apply(fault, obj, now, tool)

    def _triggered(self, fault: Fault, obj: WorldObject, now: float, tool: np.ndarray) -> bool:
        if fault.when == "start":
            return not self._started
        if fault.when == "at_time":
            return now >= fault.at_s
        if fault.when == "approach":
            near = float(np.hypot(*(tool[:2] - obj.position_m))) <= fault.within_m
            low = float(tool[2]) <= obj.grasp_point_m[2] + fault.height_m
            return not obj.held and obj.state in ("table", "dropped") and near and low
        return obj is self.held and float(tool[2]) >= self._grasp_z_m + fault.height_m

    def _apply(self, fault: Fault, obj: WorldObject, now: float, tool: np.ndarray) -> None:
        detail: dict[str, Any] = {"fault": fault.kind}
        if fault.kind == "slip":
            if obj is not self.held:
                return
            self._release(now, tool, "slipped")
            return
        if obj.held:
            return
        if fault.kind == "nudge":
            obj.position_m = obj.position_m + np.asarray(fault.offset_m)
        elif fault.kind == "push":
            obj.position_m = np.asarray(fault.to_m, dtype=float)
        elif fault.kind == "remove":
            obj.state = "removed"
        detail["position_m"] = obj.position_m.tolist()
        self.events.append(CellEvent(now, fault.kind, obj.name, detail))

    # ------------------------------------------------------------------ truth for reports
    def nearest_object(
        self, xy: np.ndarray, *, within_m: float = 0.03, colour: str | None = None
    ) -> WorldObject | None:
        """The visible object nearest to (x, y) within `within_m` (of that colour), or None."""
        best, best_d = None, within_m
        for obj in self.world.visible_objects():
            if colour is not None and obj.colour != colour:
                continue
            d = float(np.hypot(*(np.asarray(xy[:2]) - obj.position_m)))
            if d <= best_d:
                best, best_d = obj, d
        return best
