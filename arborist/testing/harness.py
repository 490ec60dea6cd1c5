"""`MissionHarness`: one mission, built and ticked step by step on the mock or sim device.

    h = MissionHarness("missions/sort.yaml", device="mock", seed=1)
    h.device_faults.lose_device(at_s=3.0)    # robot time since the run started, s
    h.world_script.slip("yellow-light")      # the cell's scripted world faults
    h.run_until_done(timeout_s=60)           # or h.tick(10), h.run_for(2.0)
    h.assert_outcome("error", reason_contains="DeviceDisconnected")
    h.assert_statuses("grasp", [RUNNING, ..., SUCCESS])
    h.assert_visited(["detect", "approach", "grasp"])

The harness drives the engine's own `MissionRun` (connect, section builders, ticking, the safe
shutdown and the run report) exactly as `arborist run` does, but lets the test stop between
ticks, script the world and the device, and read what every node did. Ticks happen at the
mission's rate_hz in robot time; the mission's timeout_s still applies.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import py_trees
from py_trees.common import Status

from arborist.mission import (
    InvalidMissionError,
    MissionRun,
    Registry,
    RunResult,
    TickObserver,
    validate_mission,
)
from arborist.mission.errors import suggest
from arborist.testing.assertions import MissionAssertionError, MissionAssertions
from arborist.testing.faults import DeviceFaults
from arborist.testing.patterns import as_status, collapse
from arborist.testing.recording import Visit, VisitRecorder
from arborist.testing.world_script import WorldScript

__all__ = ["HarnessError", "MissionAssertionError", "MissionHarness"]

Action = Callable[["MissionHarness"], Any]


class HarnessError(RuntimeError):
    """The harness was used wrongly (e.g. ticked after the mission ended)."""


@dataclass
class _Trigger:
    """An action run once after the first tick at which `due(harness)` holds."""

    label: str
    due: Callable[[MissionHarness], bool]
    action: Action
    fired: bool = False


class MissionHarness(MissionAssertions):
    """A mission on a device, ticked by the test. See the module docstring.

    mission: the mission file. device: "mock" (default) or "sim" (the real firmware in the loop).
    world: a world file overriding the mission's `world:`. seed: the device's and world's seed.
    registry: node types (default: built-ins and installed plugins). report_path: where the JSON
    report is written when the run ends (none by default). robot: an already connected Robot
    (the caller closes it). device_options: extra `arborist.drivers.connect` options (e.g.
    {"motion": "instant"} on the mock). observers: tick observers, as for run_mission.
    record / view: also write the tree log and telemetry beside the report / open a live
    meshcat view, as `arborist run` does (both need report_path; off by default, so tests start
    no server).

    Raises InvalidMissionError (listing every issue) for a mission that does not validate, and
    whatever fails while connecting or building (the arm held, the report written if it has a
    path, the robot it opened closed).
    """

    def __init__(
        self,
        mission: str | Path,
        *,
        device: str = "mock",
        world: str | Path | None = None,
        seed: int = 0,
        registry: Registry | None = None,
        report_path: str | Path | None = None,
        robot: Any = None,
        device_options: dict[str, Any] | None = None,
        observers: Iterable[TickObserver] = (),
        view: bool = False,
        record: bool = False,
    ):
        loaded, issues = validate_mission(Path(mission), registry, world=world)
        if issues:
            raise InvalidMissionError(issues)
        self.mission = loaded
        self.seed = seed
        self.report_path = Path(report_path) if report_path is not None else None
        self._end_s: float | None = None
        self._triggers: list[_Trigger] = []
        # The robot stays open after the run ends, until close(), so a test can read it.
        self._run = MissionRun(
            loaded,
            device=device,
            seed=seed,
            report_path=self.report_path,
            observers=observers,
            view=view,
            record=record,
            robot=robot,
            device_options=device_options,
            keep_robot_open=True,
        )
        self.report = self._run.report
        try:
            self._run.start()
        except BaseException as error:
            if isinstance(error, Exception):
                self._run.fail(error)
            else:
                self._run.finish("interrupted", "interrupted while starting the run")
            self._run.close()
            raise
        self.robot = self._run.robot
        self.device = self.report.device = getattr(self.robot, "kind", device)
        self.start_s = self._run.start_s
        self.context = self._run.context
        self.runner = self._run.runner
        self.recorder = VisitRecorder(self.runner.root)
        self.device_faults = DeviceFaults(self.robot, self.start_s)
        self.world_script = WorldScript(self.context, self.start_s)

    # ------------------------------------------------------------------ state
    @property
    def root(self) -> py_trees.behaviour.Behaviour:
        """The built py_trees tree."""
        return self.runner.root

    @property
    def outcome(self) -> str:
        """The run's outcome: 'running' until it ends, then success, failure, timeout, ..."""
        return self._run.outcome

    @property
    def reason(self) -> str:
        """Why the run ended ('' while running or on success)."""
        return self._run.reason

    @property
    def done(self) -> bool:
        """Whether the run has ended (any outcome)."""
        return self._run.finished

    @property
    def ticks(self) -> int:
        """Tree ticks so far."""
        return self.runner.ticks

    @property
    def time_s(self) -> float:
        """Robot time since the run started, s (frozen when the run ends)."""
        if self._end_s is not None:
            return self._end_s
        return float(self.robot.now()) - self.start_s

    @property
    def period_s(self) -> float:
        """Robot time between ticks (1 / the mission's rate_hz), s."""
        return 1.0 / self.mission.rate_hz

    @property
    def result(self) -> RunResult:
        """The run as run_mission would return it (outcome 'running' until it ends)."""
        return self._run.result

    def resource(self, name: str) -> Any:
        """A resource a section builder made (e.g. 'world'); KeyError lists what exists."""
        return self.context.resource(name)

    @property
    def world(self) -> Any:
        """The 'world' resource the mission's world section built, or None without one."""
        return self.context.resources.get("world")

    def blackboard(self, key: str) -> Any:
        """The blackboard value under `key`; KeyError naming the keys that exist."""
        try:
            return py_trees.blackboard.Blackboard.get(key)
        except KeyError:
            have = ", ".join(sorted(k.lstrip("/") for k in py_trees.blackboard.Blackboard.storage))
            raise KeyError(f"blackboard has no key '{key}' (have: {have or 'none'})") from None

    # ------------------------------------------------------------------ ticking
    def tick(self, n: int = 1) -> Status:
        """Run n ticks (each followed by one tick period of robot time); returns the root status.

        Stops early when the mission ends. HarnessError if it had already ended.
        """
        if n < 1:
            raise ValueError(f"tick: n must be >= 1, got {n}")
        if self.done:
            raise HarnessError(
                f"the mission already ended ({self.outcome}) at tick {self.ticks}; "
                "make a new harness to run it again"
            )
        for _ in range(n):
            if self.done:
                break
            self._step()
        return self.root.status

    def run_for(self, seconds: float) -> Status:
        """Tick for `seconds` of robot time (or until the mission ends); returns the root status."""
        if not seconds >= 0:
            raise ValueError(f"run_for: seconds must be >= 0, got {seconds}")
        end_s = self.time_s + seconds
        while not self.done and self.time_s < end_s - 1e-9:
            self.tick()
        return self.root.status

    def run_until_done(self, timeout_s: float | None = None) -> str:
        """Tick until the mission ends; returns the outcome.

        timeout_s: the test's limit in robot time from now, s (default: only the mission's own
        timeout_s applies). If the mission is still running then, the run is stopped and
        MissionAssertionError says so.
        """
        if timeout_s is not None and not timeout_s > 0:
            raise ValueError(f"run_until_done: timeout_s must be > 0, got {timeout_s}")
        end_s = None if timeout_s is None else self.time_s + timeout_s
        while not self.done:
            if end_s is not None and self.time_s >= end_s - 1e-9:
                self._finish("timeout", f"the test's limit of {timeout_s:g} s robot time passed")
                self._fail(f"expected the mission to end within {timeout_s:g} s of robot time")
            self.tick()
        return self.outcome

    def _step(self) -> None:
        try:
            status = self._run.tick()
        except KeyboardInterrupt:
            # Stop the arm and write the report as `arborist run` does, then let pytest stop too.
            self._record_partial_tick()
            self._finish("interrupted", "interrupted by the user (Ctrl-C)")
            raise
        except Exception as error:
            self._record_partial_tick()
            self._record(error)
            return
        self.recorder.record(self.ticks, self.time_s, self.runner.counts)
        self._fire_triggers()
        ended = self._run.verdict(status)
        if ended is not None:
            self._finish(*ended)
            return
        try:
            self.robot.sleep(self.period_s)
        except Exception as error:
            self._record(error)

    def _record_partial_tick(self) -> None:
        """What the nodes did in a tick cut short by an exception (the Runner counted it)."""
        try:
            time_s = self.time_s
        except Exception:  # a dead device must not hide the error being recorded
            time_s = float("nan")
        self.recorder.record(self.ticks + 1, time_s, self.runner.counts)

    def _freeze_clock(self) -> None:
        try:
            self._end_s = float(self.robot.now()) - self.start_s
        except Exception:  # a dead device must not hide the outcome
            self._end_s = float("nan")

    def _record(self, error: Exception) -> None:
        self._freeze_clock()
        self._run.fail(error)

    def _finish(self, outcome: str, reason: str) -> None:
        """End the run as run_mission does: stop nodes, hold the arm, fill in, write the report."""
        self._freeze_clock()
        self._run.finish(outcome, reason)

    def close(self) -> None:
        """End an unfinished run (nodes stopped, arm held, report written) and close the robot
        the harness opened; idempotent."""
        if not self.done:
            self._finish("interrupted", f"the test ended the run at tick {self.ticks}")
        self._run.close()

    def __enter__(self) -> MissionHarness:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ scripting
    def at(self, t_s: float, action: Action) -> None:
        """Run `action(harness)` once, after the first tick at robot time >= t_s since the start."""
        if not (isinstance(t_s, int | float) and math.isfinite(t_s) and t_s >= 0):
            raise ValueError(f"at: t_s must be a finite time >= 0 s, got {t_s!r}")
        self._triggers.append(_Trigger(f"at t={t_s:g} s", lambda h: h.time_s >= t_s, action))

    def after(self, node: str, status: Status | str, action: Action, *, nth: int = 1) -> None:
        """Run `action(harness)` once, after the tick in which `node` (a name or type) reaches
        `status` for the nth time (counting ticks that report that status)."""
        self.recorder.check_node(node)
        wanted = as_status(status)
        if isinstance(nth, bool) or not isinstance(nth, int) or nth < 1:
            raise ValueError(f"after: nth must be a whole number >= 1, got {nth!r}")

        def due(h: MissionHarness) -> bool:
            return h.recorder.count(node, wanted) >= nth

        self._triggers.append(_Trigger(f"after {node} {wanted.name} #{nth}", due, action))

    def _fire_triggers(self) -> None:
        for trigger in self._triggers:
            if not trigger.fired and trigger.due(self):
                trigger.fired = True
                trigger.action(self)

    # ------------------------------------------------------------------ reading
    def visits(self, node: str | None = None) -> list[Visit]:
        """Every node visit so far (or those of `node`, a name or type), in tick order."""
        return list(self.recorder.visits) if node is None else self.recorder.of(node)

    def statuses(self, node: str, *, collapse_repeats: bool = False) -> list[Status]:
        """The statuses `node` (a name or type) returned, one per tick it was ticked.

        collapse_repeats: drop consecutive repeats ([RUNNING, RUNNING, SUCCESS] -> [RUNNING,
        SUCCESS]). KeyError (with a suggestion) if no node has that name or type.
        """
        found = [v.status for v in self.recorder.of(node)]
        return collapse(found) if collapse_repeats else found

    def visited(self) -> list[str]:
        """Node names in the order they started (a node re-entered after finishing repeats)."""
        return [v.name for v in self.recorder.entries()]

    def commands(self, name: str | None = None) -> list[Any]:
        """Commands sent to the arm (arborist.drivers.Command: time_s, name, args), optionally
        only those called `name` (move_joints, open_gripper, close_gripper, stop, ...)."""
        sent = list(self.robot.commands)
        return sent if name is None else [c for c in sent if c.name == name]

    def object_record(self, object_id: str) -> dict[str, Any]:
        """The run report's record of one object; KeyError naming the objects it has."""
        try:
            return self.report.objects[str(object_id)]
        except KeyError:
            have = list(self.report.objects)
            raise KeyError(
                f"the run report has no object '{object_id}'{suggest(str(object_id), have)}; "
                f"objects: {', '.join(have) or 'none'}"
            ) from None
