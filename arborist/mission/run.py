"""Running a mission: validate, connect, tick in the robot's clock, stop safely, report.

    result = run_mission("missions/examples/count.yaml", device="mock", seed=1)
    result.outcome, result.exit_code, result.report_path

`MissionRun` is the same run step by step (start, tick, finish), for the testing harness and
tools that stop between ticks; run_mission is MissionRun.start() + loop() + finish().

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
from arborist.mission.pacing import TickPacer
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
    """The built tree of one run: ticking, status counts, the failure reason.

    MissionRun drives it (seed_blackboard(), root.setup_with_descendants(), then tick(): one
    tree tick, returning the root status); use MissionRun rather than this directly.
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

    def failure_reason(self) -> str:
        leaf = self.last_failed_leaf
        if leaf is None:
            return f"{_describe(self.root)} failed: {self.root.feedback_message}".rstrip(": ")
        message = leaf.feedback_message or "returned FAILURE"
        return f"{_describe(leaf)} failed: {message}"

    def halt(self) -> None:
        """Halt running nodes (each stops what it commands, then its terminate() runs), then
        close what the run's sections opened (context.closers: a camera's capture thread)."""
        try:
            if self.root.status is Status.RUNNING:
                self.root.stop(Status.INVALID)
        finally:
            closers, self.context.closers = self.context.closers, []
            for close in reversed(closers):
                close()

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


def _is_device_error(error: BaseException) -> bool:
    """A fault of the device or link (not a bug in arborist or a plugin)."""
    try:
        from arborist.drivers import DeviceError
    except ImportError:
        return isinstance(error, OSError)
    return isinstance(error, DeviceError | OSError)


def error_reason(error: BaseException) -> str:
    """The one-line reason a run records for an exception: 'TypeName: message'."""
    return f"{type(error).__name__}: {error}"


Connector = Callable[[str, Mission, int, bool], Any]
"""A custom way to open the robot: connect(device, mission, seed, realtime) -> Robot."""


class MissionRun:
    """One run of a validated mission, step by step: start, tick, finish. Both `run_mission`
    and the testing harness drive it, so connecting, building, ticking and the safe shutdown
    live here once.

        with MissionRun(mission, device="sim", seed=1, report_path="runs/sort-1.json") as run:
            run.start()                       # connect, context, sections, observers, setup
            while (ended := run.verdict(run.tick())) is None:  # or: ended = run.loop()
                run.robot.sleep(run.period_s)  # robot time between ticks
            result = run.finish(*ended)       # stop nodes, hold the arm, write the report

    An exception escaping the `with` block finishes the run as an error (or interrupted, for
    Ctrl-C) before it propagates.

    robot: an already connected Robot (never closed here); otherwise `connect` (default:
    arborist.drivers.connect with `device_options`) opens one, closed by finish() unless
    keep_robot_open (then by close()). observers: tick observers (their optional close() runs
    at finish). record: also write the tree log <report>.tree.jsonl and, with the default
    connector, the drivers' telemetry <report>.telemetry.csv beside the report (what
    `arborist replay` plays; left to the caller if it passes its own TreeRecorder). view: also
    open a live meshcat view (its URL is printed; implies record); a LiveView passed among
    `observers` is used either way. `context.view` is that LiveView, or None, so
    skills can publish to it without waiting.
    """

    def __init__(
        self,
        mission: Mission,
        *,
        device: str | None = None,
        seed: int = 0,
        realtime: bool = False,
        report_path: str | Path | None = None,
        observers: Iterable[TickObserver] = (),
        view: bool = False,
        record: bool = False,
        robot: Any = None,
        connect: Connector | None = None,
        device_options: dict[str, Any] | None = None,
        keep_robot_open: bool = False,
    ):
        if (record or view) and report_path is None:
            raise ValueError("MissionRun: record/view need a report_path to record beside")
        self.mission = mission
        self.device = device or mission.device
        self.seed = seed
        self.realtime = realtime
        self.report_path = Path(report_path) if report_path is not None else None
        self.observers: list[TickObserver] = list(observers)
        self.view = view
        self.recording = record or view
        self.robot = robot
        self.owns_robot = robot is None
        self.keep_robot_open = keep_robot_open
        self._connect = connect
        self._device_options = dict(device_options or {})
        self.report = RunReport(mission.name, self.device, seed, clock=lambda: 0.0)
        self.context: Context | None = None
        self.runner: Runner | None = None
        self.start_s = 0.0
        self.outcome = "running"
        self.reason = ""
        self._closed = False

    # ---------------------------------------------------------------- lifecycle
    @property
    def period_s(self) -> float:
        """Robot time between ticks (1 / the mission's rate_hz), s."""
        return 1.0 / self.mission.rate_hz

    @property
    def finished(self) -> bool:
        """Whether finish() has run."""
        return self.outcome != "running"

    def start(self) -> None:
        """Connect (unless given a robot), make the context and section resources, add the
        recorder and view observers, build the tree, seed the blackboard and set the nodes up.

        Raises whatever fails; call finish() (or fail(error)) afterwards either way, so the arm
        is held and the report written.
        """
        if self.context is not None:
            raise RuntimeError("MissionRun.start: the run has already started")
        telemetry = None
        if self.recording:
            from arborist.view import run_files

            files = run_files(self.report_path)
            # An earlier run's recordings at this path must not sit beside this run's report
            # (e.g. when connecting fails before anything is recorded).
            files.telemetry.unlink(missing_ok=True)
            files.tree.unlink(missing_ok=True)
            if self.owns_robot and self._connect is None:
                telemetry = files.telemetry
                telemetry.parent.mkdir(parents=True, exist_ok=True)
        if self.robot is None:
            self.robot = self._open_robot(telemetry)
        robot = self.robot
        self.report.clock = robot.now
        self.start_s = float(robot.now())
        self.report.start_s = self.start_s
        self._add_view_observers()
        context = self.context = Context(
            mission=self.mission,
            description=self.mission.robot,
            report=self.report,
            robot=robot,
            seed=self.seed,
            sections=dict(self.mission.sections),
            view=self._live_view(),
        )
        for name, section in self.mission.registry.sections().items():
            if section.build is not None and name in self.mission.sections:
                context.resources[name] = section.build(self.mission.sections[name], context)
        world = context.resources.get("world")
        if context.view is not None and world is not None:
            context.view.follow_world(world)
        self.runner = Runner(self.mission, context, self.observers)
        self.runner.seed_blackboard()
        self.runner.root.setup_with_descendants()

    def _open_robot(self, telemetry: Path | None) -> Any:
        if self._connect is not None:
            return self._connect(self.device, self.mission, self.seed, self.realtime)
        from arborist.drivers import connect

        return connect(
            self.device,
            robot=self.mission.robot,
            seed=self.seed,
            realtime=self.realtime,
            telemetry=telemetry,
            **self._device_options,
        )

    def _add_view_observers(self) -> None:
        """The tree recorder and, if asked, the live view (arborist.view.run_observers); left
        out when the caller passed its own TreeRecorder (a LiveView of its own is reused)."""
        if not self.recording:
            return
        from arborist.view import LiveView, TreeRecorder, run_observers

        if any(isinstance(o, TreeRecorder) for o in self.observers):
            return
        has_view = any(isinstance(o, LiveView) for o in self.observers)
        self.observers += run_observers(
            self.mission.robot, self.report_path, view=self.view and not has_view
        )

    def _live_view(self) -> Any:
        from arborist.view import live_view_of

        return live_view_of(self.observers)

    # ---------------------------------------------------------------- ticking
    def tick(self) -> Status:
        """One tree tick (tick hooks, the tree, then the observers); returns the root status."""
        if self.runner is None:
            raise RuntimeError("MissionRun.tick: call start() first")
        if self.finished:
            raise RuntimeError(f"MissionRun.tick: the run already ended ({self.outcome})")
        return self.runner.tick()

    def verdict(self, status: Status) -> tuple[str, str] | None:
        """(outcome, reason) if the root status or the mission's timeout_s ends the run now."""
        if status is Status.SUCCESS:
            return "success", ""
        if status is Status.FAILURE:
            if self.runner is None:
                raise RuntimeError("MissionRun.verdict: call start() first")
            return "failure", self.runner.failure_reason()
        if float(self.robot.now()) - self.start_s >= self.mission.timeout_s:
            return "timeout", f"still running after timeout_s = {self.mission.timeout_s:g} s"
        return None

    def loop(self) -> tuple[str, str]:
        """Tick at the mission's rate_hz in robot time until it ends: (outcome, reason).

        Ticks keep deadlines (next = previous + period), so a tick's own duration comes off the
        sleep; the report's `timing` has the rate achieved, late ticks and the worst overrun.
        """
        robot = self.robot
        pacer = TickPacer(self.period_s, float(robot.now()))
        try:
            while True:
                pacer.tick_started(float(robot.now()))
                ended = self.verdict(self.tick())
                if ended is not None:
                    return ended
                pause_s = pacer.tick_ended(float(robot.now()))
                if pause_s > 0.0:
                    robot.sleep(pause_s)
        finally:
            self.report.timing = pacer.summary()

    # ---------------------------------------------------------------- ending
    def fail(self, error: BaseException) -> RunResult:
        """Finish with outcome 'error' for an exception (traceback and kind in the report)."""
        self.report.extra["error_type"] = type(error).__name__
        self.report.extra["device_error"] = _is_device_error(error)
        self.report.extra["traceback"] = "".join(traceback.format_exception(error))
        return self.finish("error", error_reason(error))

    def finish(self, outcome: str, reason: str) -> RunResult:
        """End the run: stop running nodes, hold the arm (unless it succeeded), close the
        observers and the robot it opened, fill in and write the report (when it has a path).

        Problems while shutting down go to the report's errors, never raise. Idempotent: a
        second call returns the first result.
        """
        if outcome not in EXIT_CODES:
            raise ValueError(f"unknown outcome {outcome!r}; expected one of {list(EXIT_CODES)}")
        if self.finished:
            return self.result
        self.outcome, self.reason = outcome, reason
        self.report.outcome, self.report.reason = outcome, reason
        close_robot = self.owns_robot and not self.keep_robot_open
        self.report.errors.extend(self._shut_down(close_robot))
        if self.report_path is not None:
            self.report.write(self.report_path)
        return self.result

    @property
    def result(self) -> RunResult:
        """The run as run_mission returns it (outcome 'running' until it finishes)."""
        return RunResult(self.outcome, self.reason, self.report, self.report_path, [], self.mission)

    def close(self) -> None:
        """Finish an unfinished run ('interrupted') and close the robot it opened; idempotent."""
        if not self.finished:
            self.finish("interrupted", f"the run was closed at tick {self.ticks}")
        if self.owns_robot and self.robot is not None and not self._closed:
            self._closed = True
            self.robot.close()

    @property
    def ticks(self) -> int:
        """Tree ticks so far."""
        return self.runner.ticks if self.runner is not None else 0

    def __enter__(self) -> MissionRun:
        return self

    def __exit__(self, kind: Any, error: BaseException | None, tb: Any) -> None:
        if not self.finished:
            if isinstance(error, KeyboardInterrupt):
                self.finish("interrupted", "interrupted by the user (Ctrl-C)")
            elif isinstance(error, Exception):
                self.fail(error)
        self.close()

    def _shut_down(self, close_robot: bool) -> list[str]:
        """Stop nodes, hold the arm (unless the run succeeded), close the observers, then the
        robot; the problems met."""
        problems = []
        runner, robot, report = self.runner, self.robot, self.report
        if runner is not None:
            try:
                runner.halt()
            except Exception as error:
                problems.append(f"stopping the tree: {error_reason(error)}")
            report.ticks = runner.ticks
            report.node_status_counts = runner.status_counts()
        if robot is not None:
            if self.outcome != "success":
                try:
                    held = robot.stop()
                    if held is False:
                        problems.append("robot.stop(): the device could not be reached")
                except Exception as error:
                    problems.append(f"robot.stop(): {error_reason(error)}")
            try:
                report.duration_s = round(float(robot.now()) - report.start_s, 6)
            except Exception as error:
                problems.append(f"robot.now(): {error_reason(error)}")
        # Observers close while the robot still answers: a live view's last frame reads it.
        for observer in self.observers:
            close = getattr(observer, "close", None)
            if close is not None:
                try:
                    close()
                except Exception as error:
                    problems.append(f"closing observer {observer!r}: {error_reason(error)}")
        if robot is not None:
            if close_robot and not self._closed:
                self._closed = True
                try:
                    robot.close()
                except Exception as error:
                    problems.append(f"robot.close(): {error_reason(error)}")
        return problems


def run_mission(
    mission: str | Path,
    *,
    device: str | None = None,
    world: str | Path | None = None,
    seed: int = 0,
    realtime: bool = False,
    report_path: str | Path | None = None,
    observers: Iterable[TickObserver] = (),
    view: bool = False,
    record: bool = False,
    registry: Registry | None = None,
    robot: Any = None,
    connect: Connector | None = None,
) -> RunResult:
    """Validate and run a mission to its end; never raises for a bad mission or device fault.

    device: overrides the mission's `device:`. robot: an already connected Robot (the caller
    closes it); otherwise `connect(device, mission, seed, realtime)` (default: arborist.drivers
    .connect) opens one, and it is closed at the end. observers: called after every tick with a
    TickSnapshot; an observer's optional close() is called when the run ends. record: also write
    the tree log and telemetry beside the report, for `arborist replay`. view: also open a live
    meshcat view (implies record); off by default so library callers and tests start no server.
    `arborist run` records always and opens the view unless --no-view. See MissionRun.
    """
    path = Path(mission)
    report_path = Path(report_path) if report_path else default_report_path(path, seed)
    loaded, issues = validate_mission(path, registry, world=world)
    if issues:
        report = RunReport(loaded.name, device or loaded.device, seed, clock=lambda: 0.0)
        report.outcome = "invalid"
        report.reason = f"{len(issues)} validation error(s); nothing was run"
        report.errors = [str(issue) for issue in issues]
        return RunResult(
            "invalid", report.reason, report, report.write(report_path), issues, loaded
        )
    run = MissionRun(
        loaded,
        device=device,
        seed=seed,
        realtime=realtime,
        report_path=report_path,
        observers=observers,
        view=view,
        record=record,
        robot=robot,
        connect=connect,
    )
    try:
        run.start()
        outcome, reason = run.loop()
    except KeyboardInterrupt:
        return run.finish("interrupted", "interrupted by the user (Ctrl-C)")
    except Exception as error:
        return run.fail(error)
    return run.finish(outcome, reason)
