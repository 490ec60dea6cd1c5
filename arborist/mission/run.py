"""Running a mission: validate, connect, tick in the robot's clock, stop safely, report.

    result = run_mission("missions/examples/count.yaml", device="mock", seed=1)
    result.outcome, result.exit_code, result.report_path

Exit codes: 0 success, 1 mission failure or timeout, 2 invalid mission (nothing moved),
3 device or runtime error, 130 interrupted (Ctrl-C). The JSON report is written in every case.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
from py_trees.common import Access, Status

from arborist.mission.build import build_tree
from arborist.mission.context import Context
from arborist.mission.errors import Issue
from arborist.mission.load import Mission
from arborist.mission.registry import Registry
from arborist.mission.report import RunReport
from arborist.mission.validate import validate_mission

EXIT_CODES = {
    "success": 0,
    "failure": 1,
    "timeout": 1,
    "invalid": 2,
    "error": 3,
    "interrupted": 130,
}


@dataclass
class TickSnapshot:
    """The state after one tick, for tick observers (terminal view, live view, recorders).

    `statuses` maps each node's py_trees id (uuid) to its status; `nodes` maps the id to the
    behaviour (with .name, .arborist_type, .arborist_mark). `robot_status()` asks the robot
    once per snapshot (a device exchange on real hardware, so only when needed).
    """

    tick: int
    time_s: float
    root: py_trees.behaviour.Behaviour
    statuses: dict[Any, Status]
    nodes: dict[Any, py_trees.behaviour.Behaviour]
    robot: Any = None
    _robot_status: Any = None

    def robot_status(self) -> Any:
        """The robot's status (.q, .qd, .torque) at this tick, or None without a robot."""
        if self._robot_status is None and self.robot is not None:
            self._robot_status = self.robot.status()
        return self._robot_status

    def statuses_by_name(self) -> dict[str, str]:
        """Node name -> status name ('SUCCESS', ...); later duplicates win."""
        return {self.nodes[i].name: s.name for i, s in self.statuses.items()}


TickObserver = Callable[[TickSnapshot], None]


@dataclass
class RunResult:
    """What a run ended with. `issues` is non-empty only for an invalid mission."""

    outcome: str
    reason: str
    report: RunReport
    report_path: Path | None
    issues: list[Issue] = field(default_factory=list)
    mission: Mission | None = None

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.outcome]


def default_report_path(mission_path: str | Path, seed: int) -> Path:
    """runs/<mission file stem>-<seed>.json under the current folder."""
    return Path("runs") / f"{Path(mission_path).stem}-{seed}.json"


def _describe(node: py_trees.behaviour.Behaviour) -> str:
    kind = getattr(node, "arborist_type", type(node).__name__)
    mark = getattr(node, "arborist_mark", "")
    where = f" at {mark}" if mark else ""
    return f"{kind} '{node.name}'{where}"


class Runner:
    """One run's state: the built tree, ticking, status counts, the failure reason.

    run_mission drives it; benchmarks and tools may use it directly: seed_blackboard(),
    root.setup_with_descendants(), then tick() (one tree tick, returns the root status) or loop().
    """

    def __init__(self, mission: Mission, context: Context, observers: list[TickObserver]):
        self.mission = mission
        self.context = context
        self.observers = observers
        self.robot = context.robot
        self.root = build_tree(mission, context)
        self.counts: dict[Any, dict[Status, int]] = {}
        self.nodes = {node.id: node for node in self.root.iterate()}
        self.last_failed_leaf: py_trees.behaviour.Behaviour | None = None
        self.ticks = 0

    def seed_blackboard(self) -> None:
        py_trees.blackboard.Blackboard.clear()
        client = py_trees.blackboard.Client(name="mission")
        for key, value in self.mission.blackboard.items():
            client.register_key(key=key, access=Access.WRITE)
            client.set(key, value)

    def tick(self) -> Status:
        counts = self.counts
        for hook in self.context.tick_hooks:
            hook()
        for node in self.root.tick():
            status = node.status
            per_node = counts.get(node.id)
            if per_node is None:
                per_node = counts[node.id] = {}
            per_node[status] = per_node.get(status, 0) + 1
            if status is Status.FAILURE and not node.children:
                self.last_failed_leaf = node
        self.ticks += 1
        if self.observers:
            snapshot = TickSnapshot(
                tick=self.ticks,
                time_s=self.robot.now(),
                root=self.root,
                statuses={node.id: node.status for node in self.root.iterate()},
                nodes=self.nodes,
                robot=self.robot,
            )
            for observer in self.observers:
                observer(snapshot)
        return self.root.status

    def loop(self) -> tuple[str, str]:
        period_s = 1.0 / self.mission.rate_hz
        start_s = self.robot.now()
        while True:
            status = self.tick()
            if status is Status.SUCCESS:
                return "success", ""
            if status is Status.FAILURE:
                return "failure", self.failure_reason()
            if self.robot.now() - start_s >= self.mission.timeout_s:
                return "timeout", f"still running after timeout_s = {self.mission.timeout_s:g} s"
            self.robot.sleep(period_s)

    def failure_reason(self) -> str:
        leaf = self.last_failed_leaf
        if leaf is None:
            return f"{_describe(self.root)} failed: {self.root.feedback_message}".rstrip(": ")
        message = leaf.feedback_message or "returned FAILURE"
        return f"{_describe(leaf)} failed: {message}"

    def halt(self) -> None:
        """Terminate running nodes (their terminate() runs) without ticking further."""
        if self.root.status is Status.RUNNING:
            self.root.stop(Status.INVALID)

    def status_counts(self) -> list[dict[str, Any]]:
        rows = []
        for node in self.root.iterate():
            counts = self.counts.get(node.id, {})
            rows.append(
                {
                    "name": node.name,
                    "type": getattr(node, "arborist_type", type(node).__name__),
                    "where": getattr(node, "arborist_mark", ""),
                    "ticks": {status.name: n for status, n in counts.items()},
                }
            )
        return rows


def _connect(device: str, mission: Mission, seed: int, realtime: bool) -> Any:
    from arborist.drivers import connect

    return connect(device, robot=mission.robot, seed=seed, realtime=realtime)


def _is_device_error(error: BaseException) -> bool:
    """A fault of the device or link (not a bug in arborist or a plugin)."""
    try:
        from arborist.drivers import DeviceError
    except ImportError:
        return isinstance(error, OSError)
    return isinstance(error, DeviceError | OSError)


def _error_reason(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"


def run_mission(
    mission: str | Path,
    *,
    device: str | None = None,
    world: str | Path | None = None,
    seed: int = 0,
    realtime: bool = False,
    report_path: str | Path | None = None,
    observers: Iterable[TickObserver] = (),
    view: bool = True,
    registry: Registry | None = None,
    robot: Any = None,
    connect: Callable[[str, Mission, int, bool], Any] | None = None,
) -> RunResult:
    """Validate and run a mission to its end; never raises for a bad mission or device fault.

    device: overrides the mission's `device:`. robot: an already connected Robot (the caller
    closes it); otherwise `connect(device, mission, seed, realtime)` (default: arborist.drivers
    .connect) opens one, and it is closed at the end. observers: called after every tick with a
    TickSnapshot; an observer's optional close() is called when the run ends. view: whether a
    live view may open (`context.view`); the terminal view is an observer the CLI adds.
    """
    path = Path(mission)
    report_path = Path(report_path) if report_path else default_report_path(path, seed)
    loaded, issues = validate_mission(path, registry, world=world)
    device = device or loaded.device
    report = RunReport(loaded.name, device, seed, clock=lambda: 0.0)
    if issues:
        report.outcome = "invalid"
        report.reason = f"{len(issues)} validation error(s); nothing was run"
        report.errors = [str(issue) for issue in issues]
        return RunResult(
            "invalid", report.reason, report, report.write(report_path), issues, loaded
        )

    observer_list = list(observers)
    owns_robot = robot is None
    runner: Runner | None = None
    outcome, reason = "error", "did not start"
    try:
        if robot is None:
            robot = (connect or _connect)(device, loaded, seed, realtime)
        report.clock = robot.now
        report.start_s = robot.now()
        context = Context(
            mission=loaded,
            description=loaded.robot,
            report=report,
            robot=robot,
            seed=seed,
            sections=dict(loaded.sections),
            view=view,
        )
        for name, section in loaded.registry.sections().items():
            if section.build is not None and name in loaded.sections:
                context.resources[name] = section.build(loaded.sections[name], context)
        runner = Runner(loaded, context, observer_list)
        runner.seed_blackboard()
        runner.root.setup_with_descendants()
        outcome, reason = runner.loop()
    except KeyboardInterrupt:
        outcome, reason = "interrupted", "interrupted by the user (Ctrl-C)"
    except Exception as error:
        outcome, reason = "error", _error_reason(error)
        report.extra["error_type"] = type(error).__name__
        report.extra["device_error"] = _is_device_error(error)
        report.extra["traceback"] = traceback.format_exc()
    finally:
        report.outcome, report.reason = outcome, reason
        _shut_down(runner, robot, owns_robot, outcome, report, observer_list)
    return RunResult(outcome, reason, report, report.write(report_path), [], loaded)


def _shut_down(
    runner: Runner | None,
    robot: Any,
    owns_robot: bool,
    outcome: str,
    report: RunReport,
    observers: list[TickObserver],
) -> None:
    """Stop nodes, hold the arm (unless the run succeeded), close, fill in the report."""
    problems = []
    if runner is not None:
        try:
            runner.halt()
        except Exception as error:
            problems.append(f"stopping the tree: {_error_reason(error)}")
        report.ticks = runner.ticks
        report.node_status_counts = runner.status_counts()
    if robot is not None:
        if outcome != "success":
            try:
                held = robot.stop()
                if held is False:
                    problems.append("robot.stop(): the device could not be reached")
            except Exception as error:
                problems.append(f"robot.stop(): {_error_reason(error)}")
        try:
            report.duration_s = round(float(robot.now()) - report.start_s, 6)
        except Exception as error:
            problems.append(f"robot.now(): {_error_reason(error)}")
        if owns_robot:
            try:
                robot.close()
            except Exception as error:
                problems.append(f"robot.close(): {_error_reason(error)}")
    for observer in observers:
        close = getattr(observer, "close", None)
        if close is not None:
            try:
                close()
            except Exception as error:
                problems.append(f"closing observer {observer!r}: {_error_reason(error)}")
    report.errors.extend(problems)
