"""Running a mission: validate, connect, tick in the robot's clock, stop safely, report.

    result = run_mission("missions/examples/count.yaml", device="mock", seed=1)
    result.outcome, result.exit_code, result.report_path

`MissionRun` is the same run step by step (start, tick, finish), for the testing harness and
tools that stop between ticks; run_mission is MissionRun.start() + loop() + finish().

Exit codes: 0 success, 1 mission failure or timeout, 2 invalid mission (nothing moved),
3 device or runtime error, 4 the report could not be written (or another run holds its path),
130 interrupted (Ctrl-C), 143 terminated (SIGTERM), 129 hung up (SIGHUP). The JSON report is
written in every case but the last two of these: a run's report is its own, whatever ends it.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
from py_trees.common import Access, Status

from arborist import signals
from arborist.exitcodes import (
    EXIT_ERROR,
    EXIT_FAILURE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    EXIT_WRITE_ERROR,
)
from arborist.mission.build import build_tree
from arborist.mission.context import Context
from arborist.mission.errors import Issue
from arborist.mission.load import Mission, Trust
from arborist.mission.pacing import TickPacer
from arborist.mission.registry import Registry
from arborist.mission.report import RunReport
from arborist.mission.runfiles import ReportLock, RunFileError, check_target, clear_run_files
from arborist.mission.validate import validate_mission

EXIT_CODES = {
    "success": EXIT_OK,
    "failure": EXIT_FAILURE,
    "timeout": EXIT_FAILURE,
    "invalid": EXIT_USAGE,
    "error": EXIT_ERROR,
    "interrupted": EXIT_INTERRUPTED,
}
"""A run's outcome -> its exit status (EXIT_WRITE_ERROR when its report could not be written)."""


class TreeIndex:
    """The built tree numbered once, in pre-order (parents before children, left to right).

    `nodes[i]` is node i, `parent[i]` its parent's number (-1 for the root), `depth[i]` its
    depth below the root; `number` maps a node (the object) back to i. Observers refer to nodes
    by these numbers, so nothing per tick turns ids into text or rebuilds a table.
    """

    def __init__(self, root: py_trees.behaviour.Behaviour):
        self.nodes: list[py_trees.behaviour.Behaviour] = []
        self.parent: list[int] = []
        self.depth: list[int] = []
        stack: list[tuple[py_trees.behaviour.Behaviour, int, int]] = [(root, -1, 0)]
        while stack:
            node, parent, depth = stack.pop()
            number = len(self.nodes)
            self.nodes.append(node)
            self.parent.append(parent)
            self.depth.append(depth)
            for child in reversed(node.children):
                stack.append((child, number, depth + 1))
        self.number: dict[py_trees.behaviour.Behaviour, int] = {
            node: i for i, node in enumerate(self.nodes)
        }

    def __len__(self) -> int:
        return len(self.nodes)


class TickSnapshot:
    """The state after one tick, for tick observers (terminal view, live view, recorder).

    `changes` lists (node number, status) for the nodes whose status changed in this tick, or
    that were ticked and ended (SUCCESS/FAILURE) in it, in the order met; node numbers index
    `index` (the run's TreeIndex). Observers that need only what changed read `changes`: their
    cost follows the tick's work, not the tree's size. `statuses` (node id -> Status of every
    node) and `nodes` (id -> behaviour) remain for observers that want the whole tree; the
    former is built on first use. `robot_status()` is the newest state the run already has
    (the telemetry hook's last sample) and asks the robot only when there is none.
    """

    __slots__ = (
        "_last_status",
        "_robot_status",
        "_statuses",
        "changes",
        "index",
        "nodes",
        "robot",
        "root",
        "tick",
        "time_s",
    )

    def __init__(
        self,
        tick: int,
        time_s: float,
        root: py_trees.behaviour.Behaviour,
        statuses: dict[Any, Status] | None = None,
        nodes: dict[Any, py_trees.behaviour.Behaviour] | None = None,
        robot: Any = None,
        _robot_status: Any = None,
        *,
        changes: list[tuple[int, Status]] | None = None,
        index: TreeIndex | None = None,
        last_status: Callable[[], Any] | None = None,
    ):
        self.tick = tick
        self.time_s = time_s
        self.root = root
        self._statuses = statuses
        self.nodes = nodes if nodes is not None else {n.id: n for n in root.iterate()}
        self.robot = robot
        self._robot_status = _robot_status
        self.changes = changes
        self.index = index
        self._last_status = last_status

    @property
    def statuses(self) -> dict[Any, Status]:
        """Node id -> status of every node (built on first use: O(tree size))."""
        if self._statuses is None:
            self._statuses = {node.id: node.status for node in self.root.iterate()}
        return self._statuses

    def robot_status(self) -> Any:
        """The robot's status (.q, .qd, .torque) at this tick, or None without a robot."""
        if self._robot_status is None:
            if self._last_status is not None:
                self._robot_status = self._last_status()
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
    write_error: str = ""
    """Why the report could not be written ('' when it was)."""
    signum: int | None = None
    """The signal that interrupted the run, if one did."""
    recording_error: str = ""
    """Why the recording stopped early ('' when it is whole): the outcome stands, exit 4."""

    @property
    def exit_code(self) -> int:
        if self.write_error or self.recording_error:
            return EXIT_WRITE_ERROR
        if self.outcome == "interrupted" and self.signum is not None:
            return signals.exit_code(self.signum)
        return EXIT_CODES[self.outcome]


def default_report_path(mission_path: str | Path, seed: int, device: str = "sim") -> Path:
    """runs/<mission file stem>-<device>-<seed>.json under the current folder.

    The device is in the name so that a failed run on one device (a hid run with no board)
    never replaces the files of a good run on another (the simulator's).
    """
    return Path("runs") / f"{Path(mission_path).stem[:100]}-{device}-{seed}.json"


STATUS_ORDER = (Status.RUNNING, Status.SUCCESS, Status.FAILURE, Status.INVALID)
_SLOT = {id(status): i for i, status in enumerate(STATUS_ORDER)}


def _watch_stops(node: py_trees.behaviour.Behaviour, stopped: list) -> None:
    """Note `node` in `stopped` whenever it is stopped: the one way a node's status changes
    (to INVALID, by a composite or decorator above it) without py_trees' tick visiting it."""
    inner = node.stop

    def stop(new_status: Status = Status.INVALID) -> None:
        inner(new_status)
        stopped.append(node)

    node.stop = stop  # type: ignore[method-assign]


def _kept(nodes: Iterator[Any], into: list[Any]) -> Iterator[Any]:
    """The nodes, each also appended to `into` as it passes."""
    for node in nodes:
        into.append(node)
        yield node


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
        self._take_tree(build_tree(mission, context))

    @classmethod
    def of_tree(
        cls, root: py_trees.behaviour.Behaviour, context: Any, observers: list[TickObserver]
    ) -> Runner:
        """A Runner around a tree built elsewhere (benchmarks, tools); `context` needs
        `robot` (with now()) and `tick_hooks`."""
        runner = cls.__new__(cls)
        runner.mission = None
        runner.context = context
        runner.observers = observers
        runner.robot = context.robot
        runner._take_tree(root)
        return runner

    def _take_tree(self, root: py_trees.behaviour.Behaviour) -> None:
        self.root = root
        # Visits per node and status: a list of 4 counts (STATUS_ORDER) per node, found by the
        # node itself and the status's identity, so counting never hashes a UUID or an Enum.
        self._tally: dict[py_trees.behaviour.Behaviour, list[int]] = {}
        self.nodes = {node.id: node for node in self.root.iterate()}
        self.last_failed_leaf: py_trees.behaviour.Behaviour | None = None
        self.ticks = 0
        self.index = TreeIndex(self.root)
        self._tally.update((node, [0, 0, 0, 0]) for node in self.index.nodes)
        #: the newest robot state without an exchange (the recording's telemetry hook), or None
        self.last_status: Callable[[], Any] | None = None
        self._shown: dict[py_trees.behaviour.Behaviour, Status] = {}
        self._stopped: list[py_trees.behaviour.Behaviour] = []
        if self.observers:
            for node in self.index.nodes:
                _watch_stops(node, self._stopped)

    def seed_blackboard(self) -> None:
        py_trees.blackboard.Blackboard.clear()
        client = py_trees.blackboard.Client(name="mission")
        for key, value in self.mission.blackboard.items():
            client.register_key(key=key, access=Access.WRITE)
            client.set(key, value)

    @property
    def counts(self) -> dict[Any, dict[Status, int]]:
        """Ticks per node id and status so far ({node.id: {Status: n}}, visited nodes only)."""
        return {
            node.id: {STATUS_ORDER[i]: n for i, n in enumerate(tally) if n}
            for node, tally in self._tally.items()
            if any(tally)
        }

    def tick(self) -> Status:
        for hook in self.context.tick_hooks:
            hook()
        tally, slot, failure = self._tally, _SLOT, Status.FAILURE
        observers = self.observers
        visited: list[py_trees.behaviour.Behaviour] = []
        ticked = self.root.tick()
        if observers:  # they are told what changed: keep the nodes ticked
            ticked = _kept(ticked, visited)
        for node in ticked:
            status = node.status
            tally[node][slot[id(status)]] += 1
            if status is failure and not node.children:
                self.last_failed_leaf = node
        self.ticks += 1
        if observers:
            snapshot = TickSnapshot(
                self.ticks,
                self.robot.now(),
                self.root,
                None,
                self.nodes,
                self.robot,
                changes=self._changes(visited),
                index=self.index,
                last_status=self.last_status,
            )
            for observer in observers:
                observer(snapshot)
        return self.root.status

    def _changes(self, visited: list[py_trees.behaviour.Behaviour]) -> list[tuple[int, Status]]:
        """(number, status) of the nodes whose status changed since the last tick (the ticked
        nodes, and those a composite stopped: reset to INVALID without being ticked), and of
        the ticked nodes that ended in this tick (a node run again counts each time)."""
        shown, number = self._shown, self.index.number
        changes = []
        running = Status.RUNNING
        for node in visited:
            status = node.status
            if status is not running or shown.get(node) is not status:
                shown[node] = status
                changes.append((number[node], status))
        stopped = self._stopped
        if stopped:
            for node in stopped:  # a ticked node was handled above: shown is up to date
                status = node.status
                if shown.get(node, Status.INVALID) is not status:
                    shown[node] = status
                    changes.append((number[node], status))
            stopped.clear()
        return changes

    def changes_since_tick(self) -> list[tuple[int, Status]]:
        """Status changes since the last tick (e.g. the nodes halt() stopped)."""
        return self._changes([])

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
            counts = self._tally.get(node, ())
            rows.append(
                {
                    "name": node.name,
                    "type": getattr(node, "arborist_type", type(node).__name__),
                    "where": getattr(node, "arborist_mark", ""),
                    "ticks": {STATUS_ORDER[i].name: n for i, n in enumerate(counts) if n},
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
    at finish). echo_warnings: also print the set-up's warnings (an uncalibrated simulated arm
    homed) on stderr; they are in the report either way. record: also record the run into
    <report>.mcap beside the report
    (arborist.recording: joint states from the robot's telemetry hook, tree changes, skills'
    publications, object events, the report; what `arborist replay` plays; a RunRecorder the
    caller passes among `observers` is used instead, and a live-plot server among them
    receives the same messages). view: also open a live meshcat view (its URL is printed;
    implies record); a LiveView passed among `observers` is used either way. `context.view` is
    what the skills publish to without waiting: the recorder and that LiveView, or None.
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
        allow_uncalibrated: bool = False,
        echo_warnings: bool = True,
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
        self.allow_uncalibrated = allow_uncalibrated
        self.echo_warnings = echo_warnings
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
        recorder = self._add_recorder()
        if self.robot is None:
            self.robot = self._open_robot(None)
        robot = self.robot
        self.report.clock = robot.now
        # arm-host (#19): an uncalibrated arm is refused on hid, homed on sim, before any move.
        self.report.extra["calibration"] = _ensure_calibrated(
            robot, self.allow_uncalibrated, self.report, echo=self.echo_warnings
        )
        self.start_s = float(robot.now())
        self.report.start_s = self.start_s
        if recorder is not None:
            recorder.attach(robot)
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
        if recorder is not None:
            recorder.follow_runner(self.runner)
            self.runner.last_status = recorder.last_status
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

    def _recorder(self) -> Any:
        """The run's RunRecorder among the observers, or None."""
        if not self.recording:
            return None
        from arborist.recording.recorder import RunRecorder

        return next((o for o in self.observers if isinstance(o, RunRecorder)), None)

    def _add_recorder(self) -> Any:
        """With record (or view): the one recording <report>.mcap, made before connecting so a
        failed connect still leaves the inputs and the report in it; an earlier run's files at
        this path are removed first. A RunRecorder the caller passed is used instead. A
        live-plot server among the observers (arborist.recording.live) receives every message."""
        if not self.recording:
            return None
        recorder = self._recorder()
        if recorder is None:
            from arborist.recording.files import run_files
            from arborist.recording.recorder import RunRecorder

            files = run_files(self.report_path)
            for old in (files.recording, files.telemetry, files.tree):
                old.unlink(missing_ok=True)
            live = next((o for o in self.observers if getattr(o, "is_live_plot", False)), None)
            recorder = RunRecorder(files.recording, live=live)
            self.observers.insert(0, recorder)
        recorder.report = self.report
        self.report.listeners.append(recorder.object_event)
        recorder.write_inputs(self.mission, device=self.device, seed=self.seed)
        return recorder

    def _add_view_observers(self) -> None:
        """If asked, the live view (arborist.view.run_observers, which also prints its URL); a
        LiveView the caller passed among the observers is used instead."""
        if not self.view:
            return
        from arborist.view import LiveView, run_observers

        if any(isinstance(o, LiveView) for o in self.observers):
            return
        self.observers += run_observers(self.mission.robot, self.report_path, view=True)

    def _live_view(self) -> Any:
        """What skills publish to (`context.view`): the recorder and the live view together,
        either one alone, or None."""
        from arborist.view import live_view_of

        live = live_view_of(self.observers)
        recorder = self._recorder()
        if recorder is None:
            return live
        from arborist.recording.recorder import ViewFanout

        return ViewFanout(recorder, live)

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
        """Finish with outcome 'error' for an exception, or any BaseException a node or plugin
        raised (SystemExit too); traceback and kind in the report. A signal's exception
        finishes the run as 'interrupted' instead."""
        if signals.is_signal(error):
            return self.interrupt(signals.signal_of(error))
        with signals.deferred():
            self.report.extra["error_type"] = type(error).__name__
            self.report.extra["device_error"] = _is_device_error(error)
            self.report.extra["traceback"] = "".join(traceback.format_exception(error))
            self.report.errors.append(error_reason(error))
            return self.finish("error", error_reason(error))

    def interrupt(self, signum: int) -> RunResult:
        """Finish as 'interrupted' by a signal (the arm is held, what was recorded is kept)."""
        self._signum = signum
        return self.finish("interrupted", f"{signals.describe(signum)} at tick {self.ticks}")

    _signum: int | None = None
    _write_error: str = ""
    _recording_error: str = ""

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
        with signals.deferred():  # a signal now is noted; the shut-down and report complete
            self.outcome, self.reason = outcome, reason
            self.report.outcome, self.report.reason = outcome, reason
            close_robot = self.owns_robot and not self.keep_robot_open
            self.report.errors.extend(self._shut_down(close_robot))
            late = signals.received()
            if late is not None and self.outcome != "interrupted":
                self._signum = late
                self.outcome = self.report.outcome = "interrupted"
                self.reason = self.report.reason = (
                    f"{signals.describe(late)} during the shut-down, after: {outcome}"
                    + (f": {reason}" if reason else "")
                )
            if self.outcome == "interrupted" and self._signum is None:
                self._signum = late
            if self.report_path is not None:
                try:
                    self.report.write(self.report_path)
                except RunFileError as error:
                    self._write_error = str(error)
        return self.result

    @property
    def result(self) -> RunResult:
        """The run as run_mission returns it (outcome 'running' until it finishes)."""
        return RunResult(
            self.outcome,
            self.reason,
            self.report,
            self.report_path,
            [],
            self.mission,
            write_error=self._write_error,
            signum=self._signum,
            recording_error=self._recording_error,
        )

    def close(self) -> None:
        """Finish an unfinished run ('interrupted') and close the robot it opened; idempotent."""
        if not self.finished:
            self.finish("interrupted", f"the run was closed at tick {self.ticks}")
        if self.owns_robot and self.robot is not None and not self._closed:
            self._closed = True
            with signals.deferred():
                self.robot.close()

    @property
    def ticks(self) -> int:
        """Tree ticks so far."""
        return self.runner.ticks if self.runner is not None else 0

    def __enter__(self) -> MissionRun:
        return self

    def __exit__(self, kind: Any, error: BaseException | None, tb: Any) -> None:
        if not self.finished and error is not None:
            self.fail(error)  # 'interrupted' for a signal, else 'error' (SystemExit too)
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
        recorder = self._recorder()
        failure = recorder.log.failure if recorder is not None else ""
        if failure:
            self._recording_error = f"the recording was cut short: {failure}"
            problems.append(self._recording_error)
        if robot is not None:
            if close_robot and not self._closed:
                self._closed = True
                try:
                    robot.close()
                except Exception as error:
                    problems.append(f"robot.close(): {error_reason(error)}")
        return problems


def _ensure_calibrated(robot: Any, allow: bool, report: RunReport, *, echo: bool = True) -> str:
    """arborist.drivers.homing.ensure_calibrated, its warnings in the report and on stderr."""
    import sys

    from arborist.drivers.homing import ensure_calibrated

    def warn(message: str) -> None:
        report.note(message, level="warning")
        if echo:
            print(f"arborist: warning: {message}", file=sys.stderr)

    return ensure_calibrated(robot, allow_uncalibrated=allow, warn=warn)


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
    trust: Trust | None = None,
    allow_uncalibrated: bool = False,
) -> RunResult:
    """Validate and run a mission to its end; never raises for a bad mission or device fault.

    device: overrides the mission's `device:`. robot: an already connected Robot (the caller
    closes it); otherwise `connect(device, mission, seed, realtime)` (default: arborist.drivers
    .connect) opens one, and it is closed at the end. observers: called after every tick with a
    TickSnapshot; an observer's optional close() is called when the run ends. record: also record
    the run into <report>.mcap beside the report, for `arborist replay`. view: also open a live
    meshcat view (implies record); off by default so library callers and tests start no server.
    `arborist run` records always and opens the view unless --no-view. trust: where plugin
    code may come from (see arborist.mission.load.Trust). allow_uncalibrated: run on a real
    board that is not calibrated (else refused, exit 3). See MissionRun.

    The report path is locked for the run (a second live run on it is refused: exit 4), and the
    previous run's report and recordings there are removed before validation's result is known.
    """
    path = Path(mission)
    report = RunReport(path.stem, device or "sim", seed, clock=lambda: 0.0)
    run: MissionRun | None = None
    lock: ReportLock | None = None
    try:
        loaded, issues = validate_mission(path, registry, world=world, trust=trust)
        signals.check()  # a signal during validation may have been swallowed by plugin code
        report.mission, report.device = loaded.name, device or loaded.device
        if report_path is None:
            report_path = default_report_path(path, seed, report.device)
        report_path = Path(report_path)
        check_target(report_path)  # a folder or device there: refused before anything moves
        lock = ReportLock(report_path)
        lock.acquire()
        # (recordings the caller writes through its own observers are the caller's to clear)
        report.errors.extend(clear_run_files(report_path, recordings=record or view))
        signals.check()
        if issues:
            report.outcome = "invalid"
            report.reason = f"{len(issues)} validation error(s); nothing was run"
            report.errors = [str(issue) for issue in issues]
            return _written(
                RunResult("invalid", report.reason, report, report_path, issues, loaded)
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
            allow_uncalibrated=allow_uncalibrated,
        )
        try:
            run.start()
            signals.check()
            run.context.tick_hooks.append(signals.check)  # a swallowed signal stops it too
            outcome, reason = run.loop()
        except BaseException as error:  # SystemExit from a node too: arm held, report written
            return run.fail(error)
        return run.finish(outcome, reason)
    except RunFileError as error:  # the lock, or clearing: nothing was run
        result = RunResult("error", str(error), report, None)
        result.write_error = str(error)
        return result
    except BaseException as error:
        if not signals.is_signal(error):
            raise
        if run is not None:  # interrupted in between: still finish the run
            return run.interrupt(signals.signal_of(error))
        return _report_interrupted(
            path, report, report_path, lock, signals.signal_of(error), seed=seed
        )
    finally:
        if lock is not None:
            lock.release()


def report_interrupted(
    mission: str | Path,
    signum: int,
    *,
    device: str | None = None,
    seed: int = 0,
    report_path: str | Path | None = None,
) -> RunResult:
    """The report of a run a signal ended before run_mission began (e.g. while the plugins
    loaded): outcome 'interrupted', written at the run's report path unless another live run
    holds it."""
    path = Path(mission)
    device = device or _written_device(path)
    report = RunReport(path.stem, device, seed, clock=lambda: 0.0)
    return _report_interrupted(path, report, report_path, None, signum, seed=seed)


def _written_device(path: Path) -> str:
    """The mission's `device:` if its file says one plainly, else 'sim' (for the report's name)."""
    from arborist.mission.load import DEVICES
    from arborist.yamlsource import YamlSyntaxError, load_yaml

    try:
        data, _ = load_yaml(path)
    except (OSError, YamlSyntaxError):
        return "sim"
    device = data.get("device") if isinstance(data, dict) else None
    return device if device in DEVICES else "sim"


def _report_interrupted(
    path: Path,
    report: RunReport,
    report_path: str | Path | None,
    lock: ReportLock | None,
    signum: int,
    *,
    seed: int,
) -> RunResult:
    with signals.deferred():
        report.outcome, report.reason = (
            "interrupted",
            f"{signals.describe(signum)} before the run started",
        )
        if report_path is None:
            report_path = default_report_path(path, seed, report.device)
        result = RunResult("interrupted", report.reason, report, Path(report_path), signum=signum)
        own = lock or ReportLock(report_path)
        acquired = False
        if not own.held:
            try:
                own.acquire()
            except RunFileError:
                return result  # the path is another live run's: leave it alone
            acquired = True
        try:
            if acquired:  # nothing of an earlier run may stay beside this report
                clear_run_files(report_path)
            return _written(result)
        finally:
            if acquired and lock is None:
                own.release()


def _written(result: RunResult) -> RunResult:
    """Write a result's report (no run made it); a failure goes to write_error."""
    try:
        result.report.write(result.report_path)
    except RunFileError as error:
        result.write_error = str(error)
    return result
