"""Replaying a recorded run in the live scene: the arm, the tree panel and the world's objects.

`load_recording` reads a run's MCAP recording (<run>.mcap, arborist.recording), or a run of the
older format (the drivers' telemetry CSV and the tree JSON-lines file; either may be missing,
not both); `play` walks the recording in frames at a chosen speed, publishing the arm pose,
node statuses and object poses of each moment to a `LiveView`. A recording of the MCAP format
carries the world's table, bins and objects, so replay draws them without the world file.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from arborist.view.recorder import FORMAT_VERSION, run_files
from arborist.view.tree_panel import STATUS_LETTERS, TreeLayout, TreeLayoutError, TreeRow
from arborist.view.world_state import BinState, ObjectState, TableState

_LETTER_STATUS = {letter: status for status, letter in STATUS_LETTERS.items()}


class ReplayError(ValueError):
    """A recording cannot be read; the message names the file and line."""


@dataclass(frozen=True)
class TreeLog:
    """Tree snapshots: layouts, and per tick its time (s), layout index and status letters."""

    layouts: tuple[TreeLayout, ...]
    time_s: np.ndarray
    layout_index: np.ndarray
    status: tuple[str, ...]
    q_rad: np.ndarray | None  # (n_ticks, 3) when every tick carried q
    gripper: np.ndarray | None

    def statuses_at(self, index: int) -> tuple[TreeLayout, dict[str, str]]:
        """The layout and {row id: status} of tick `index`."""
        layout = self.layouts[int(self.layout_index[index])]
        letters = self.status[index]
        return layout, {
            row.id: _LETTER_STATUS[c] for row, c in zip(layout.rows, letters, strict=True)
        }


@dataclass(frozen=True)
class RecordedWorld:
    """The world as recorded: table and bins, and every object's state at each change."""

    table: TableState | None
    bins: tuple[BinState, ...]
    time_s: np.ndarray
    objects: tuple[tuple[ObjectState, ...], ...]


@dataclass(frozen=True)
class Recording:
    """A run to replay: arm samples (time_s, q_rad (n, 3), gripper 0..1), the tree log and,
    from an MCAP recording, the world."""

    robot_time_s: np.ndarray
    q_rad: np.ndarray
    gripper: np.ndarray
    tree: TreeLog | None
    world: RecordedWorld | None = None

    @property
    def empty(self) -> bool:
        """Nothing to play: no arm sample and no tree tick."""
        return not len(self.robot_time_s) and (self.tree is None or not len(self.tree.time_s))

    @property
    def start_s(self) -> float:
        """Robot time of the first sample, s."""
        starts = [float(t[0]) for t in self._times() if len(t)]
        return min(starts) if starts else 0.0

    @property
    def end_s(self) -> float:
        """Robot time of the last sample, s."""
        ends = [float(t[-1]) for t in self._times() if len(t)]
        return max(ends) if ends else 0.0

    def _times(self) -> list[np.ndarray]:
        times = [self.robot_time_s]
        if self.tree is not None:
            times.append(self.tree.time_s)
        return times


def load_tree_log(path: str | Path) -> TreeLog:
    """Read a tree JSON-lines file; any malformed line raises ReplayError naming file:line."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as error:
        raise ReplayError(f"{path}: cannot read: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise ReplayError(f"{path}: not UTF-8 text ({error.reason})") from None
    layouts: list[TreeLayout] = []
    times: list[float] = []
    index: list[int] = []
    status: list[str] = []
    qs: list[list[float] | None] = []
    grips: list[float | None] = []
    last_t = 0.0
    for number, line in enumerate(lines, start=1):
        where = f"{path}:{number}"
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            raise ReplayError(f"{where}: not JSON: {error.msg}") from None
        if not isinstance(record, dict):
            raise ReplayError(f"{where}: expected a JSON object, got {type(record).__name__}")
        kind = record.get("type")
        if kind == "tree":
            if record.get("version") != FORMAT_VERSION:
                raise ReplayError(
                    f"{where}: tree log version {record.get('version')!r} "
                    f"is not supported (expected {FORMAT_VERSION})"
                )
            try:
                layouts.append(TreeLayout.from_json(record.get("rows")))
            except TreeLayoutError as error:
                raise ReplayError(f"{where}: {error}") from None
        elif kind == "tick":
            if not layouts:
                raise ReplayError(f"{where}: a tick before any tree line")
            rows = len(layouts[-1].rows)
            letters = record.get("status")
            if not isinstance(letters, str) or len(letters) != rows:
                raise ReplayError(
                    f"{where}: status must be text of {rows} letters, got {letters!r}"
                )
            bad = set(letters) - set(_LETTER_STATUS)
            if bad:
                raise ReplayError(f"{where}: unknown status letters {sorted(bad)}; use R S F I")
            t = record.get("t", last_t)
            if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
                raise ReplayError(f"{where}: t must be a finite number of seconds, got {t!r}")
            if t < last_t:
                raise ReplayError(f"{where}: t {t} goes back in time (previous {last_t})")
            last_t = float(t)
            times.append(float(t))
            index.append(len(layouts) - 1)
            status.append(letters)
            qs.append(_optional_vector(record.get("q"), where))
            grips.append(_optional_number(record.get("gripper"), where, "gripper"))
        else:
            raise ReplayError(f"{where}: unknown record type {kind!r}; expected 'tree' or 'tick'")
    if not layouts:
        raise ReplayError(f"{path}: no tree line; is this a tree log written by arborist?")
    q = np.array(qs, dtype=float) if qs and all(v is not None for v in qs) else None
    grip = np.array(grips, dtype=float) if grips and all(v is not None for v in grips) else None
    return TreeLog(
        tuple(layouts),
        np.array(times, dtype=float),
        np.array(index, dtype=int),
        tuple(status),
        q,
        grip,
    )


def _optional_vector(value: Any, where: str) -> list[float] | None:
    if value is None:
        return None
    if (
        not isinstance(value, list)
        or len(value) != 3
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        or not all(math.isfinite(v) for v in value)
    ):
        raise ReplayError(f"{where}: q must be a list of 3 finite angles (rad), got {value!r}")
    return [float(v) for v in value]


def _optional_number(value: Any, where: str, name: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ReplayError(f"{where}: {name} must be a finite number, got {value!r}")
    return float(value)


def load_recording(
    run: str | Path | None = None,
    *,
    telemetry: str | Path | None = None,
    tree: str | Path | None = None,
) -> Recording:
    """A run's recording from its report path, .mcap path or stem, or from explicit telemetry /
    tree files of the older format.

    The run's <run>.mcap is read when it exists; otherwise the older files named by the run
    stem (missing ones are skipped; at least one of the two must exist).
    """
    if run is not None and telemetry is None and tree is None:
        from arborist.recording.reader import RecordingError, load_run, recording_path

        mcap = recording_path(run)
        if mcap.is_file() or Path(run).suffix == ".mcap":
            try:
                return recording_from_log(load_run(mcap))
            except RecordingError as error:
                raise ReplayError(str(error)) from None
    return _load_legacy(run, telemetry=telemetry, tree=tree)


def recording_from_log(log: Any) -> Recording:
    """A Recording from an arborist.recording RunLog (arm, tree panel, world)."""
    telemetry = log.telemetry
    tree = None
    if log.layout:
        rows = tuple(
            TreeRow(str(n.get("index", i)), str(n.get("name", "")), int(n.get("depth", 0)),
                    str(n.get("class", "Behaviour")))
            for i, n in enumerate(log.layout)
        )  # fmt: skip
        layout = TreeLayout(rows)
        letters = ["I"] * len(rows)
        times: list[float] = []
        status: list[str] = []
        for event in log.tree_events:
            letters[event.node] = STATUS_LETTERS[event.status]
            if times and times[-1] == event.t_s:
                status[-1] = "".join(letters)
            else:
                times.append(event.t_s)
                status.append("".join(letters))
        tree = TreeLog(
            (layout,),
            np.array(times, dtype=float),
            np.zeros(len(times), dtype=int),
            tuple(status),
            None,
            None,
        )
    return Recording(
        np.asarray(telemetry.time_s, float),
        np.asarray(telemetry.q_rad, float),
        np.asarray(telemetry.gripper_opening, float),
        tree,
        _world_of(log),
    )


def _world_of(log: Any) -> RecordedWorld | None:
    if log.world_scene is None and not log.world_objects:
        return None
    table = bins = None
    if log.world_scene is not None:
        try:
            t = log.world_scene["table"]
            table = TableState(tuple(t["centre_m"]), tuple(t["size_m"]), float(t["thickness_m"]))
            bins = tuple(
                BinState(b["name"], _colour(b["colour"]), float(b["x_m"]), float(b["y_m"]),
                         tuple(b["size_m"]), float(b["height_m"]))
                for b in log.world_scene["bins"]
            )  # fmt: skip
        except (KeyError, TypeError, ValueError) as error:
            raise ReplayError(f"{log.path}: /world/scene: bad table or bin ({error})") from None
    state: dict[str, ObjectState] = {}
    times, frames = [], []
    for t, objects in log.world_objects:
        for o in objects:
            try:
                x, y, z = (float(v) for v in o["position_m"])
                state[str(o["id"])] = ObjectState(
                    str(o["id"]), _colour(o.get("colour", "white")), x, y,
                    float(o.get("size_m", 0.03)), float(o.get("height_m", 0.03)),
                    str(o.get("shape", "cube")), z, bool(o["held"]),
                )  # fmt: skip
            except (KeyError, TypeError, ValueError) as error:
                raise ReplayError(f"{log.path}: /world/objects at {t} s: {error}") from None
        times.append(t)
        frames.append(tuple(state.values()))
    return RecordedWorld(table, bins or (), np.array(times, dtype=float), tuple(frames))


def _colour(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


def _load_legacy(
    run: str | Path | None,
    *,
    telemetry: str | Path | None,
    tree: str | Path | None,
) -> Recording:
    files = run_files(run) if run is not None else None
    telemetry_path = Path(telemetry) if telemetry else (files.telemetry if files else None)
    tree_path = Path(tree) if tree else (files.tree if files else None)
    explicit = {"telemetry": telemetry is not None, "tree": tree is not None}
    log = None
    if tree_path is not None and (explicit["tree"] or tree_path.is_file()):
        log = load_tree_log(tree_path)
    samples = None
    if telemetry_path is not None and (explicit["telemetry"] or telemetry_path.is_file()):
        from arborist.drivers.telemetry import TelemetryError, load_telemetry

        try:
            samples = load_telemetry(telemetry_path)
        except (TelemetryError, FileNotFoundError, OSError) as error:
            raise ReplayError(str(error)) from None
    if samples is None and log is None:
        looked = [p for p in (files.recording if files else None, telemetry_path, tree_path) if p]
        raise ReplayError(
            f"nothing to replay: no recording found (looked for {', '.join(map(str, looked))})"
        )
    if samples is not None and len(samples):
        return Recording(
            np.asarray(samples.time_s, float),
            np.asarray(samples.q_rad, float),
            np.asarray(samples.gripper_opening, float),
            log,
        )
    if log is not None and log.q_rad is not None:
        grip = log.gripper if log.gripper is not None else np.full(len(log.time_s), np.nan)
        return Recording(log.time_s, log.q_rad, grip, log)
    return Recording(np.zeros(0), np.zeros((0, 3)), np.zeros(0), log)


@dataclass(frozen=True)
class PlayStats:
    """What a replay did: frames published, recorded seconds covered and wall seconds taken."""

    frames: int
    recorded_s: float
    wall_s: float


def play(
    recording: Recording,
    view: Any,
    *,
    speed: float = 1.0,
    start_s: float | None = None,
    end_s: float | None = None,
    frame_rate_hz: float = 60.0,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> PlayStats:
    """Play the recording from start_s to end_s (robot time, s) at `speed` x real time.

    Each frame publishes the newest arm sample and tree tick at or before the current recorded
    time; nothing is published for a frame in which neither changed.
    """
    if not (speed > 0 and math.isfinite(speed)):
        raise ValueError(f"speed must be a finite number > 0, got {speed}")
    first = recording.start_s if start_s is None else float(start_s)
    last = recording.end_s if end_s is None else float(end_s)
    if last < first:
        raise ValueError(f"end {last} s is before start {first} s")
    period = 1.0 / frame_rate_hz
    world = recording.world
    if world is not None:
        if world.table is not None:
            view.publish_table(world.table)
        view.publish_bins(world.bins)
    wall0 = clock()
    frames = 0
    robot_index = tick_index = world_index = -1
    layout_shown = None
    while True:
        now_s = min(last, first + (clock() - wall0) * speed)
        changed = False
        i = int(np.searchsorted(recording.robot_time_s, now_s, side="right")) - 1
        if i >= 0 and i != robot_index:
            grip = float(recording.gripper[i])
            view.publish_robot(recording.q_rad[i], None if math.isnan(grip) else grip)
            robot_index = i
            changed = True
        tree = recording.tree
        if tree is not None:
            k = int(np.searchsorted(tree.time_s, now_s, side="right")) - 1
            if k >= 0 and k != tick_index:
                layout, statuses = tree.statuses_at(k)
                if layout is not layout_shown:
                    view.set_tree(layout)
                    layout_shown = layout
                view.publish_tree(statuses)
                tick_index = k
                changed = True
        if world is not None and len(world.time_s):
            w = max(0, int(np.searchsorted(world.time_s, now_s, side="right")) - 1)
            if w != world_index:
                view.publish_objects(world.objects[w])
                world_index = w
                changed = True
        frames += changed
        if now_s >= last:
            break
        sleep(period)
    return PlayStats(frames, last - first, clock() - wall0)
