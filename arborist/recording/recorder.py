"""The one recorder of a run: tick observer, telemetry hook and publisher, into one MCAP file.

    recorder = RunRecorder(run_files(report_path).mcap)
    recorder.write_inputs(mission, device="sim", seed=1)
    recorder.attach(robot)              # the drivers' telemetry hook: every exchange, batched
    observers.append(recorder)          # tree status changes, current object, world objects
    report.listeners.append(recorder.object_event)
    ...
    recorder.close(report)              # the report, the file's summary; the robot's hook back

Per tick it writes only what changed (the snapshot's `changes`); joint states arrive through
the telemetry hook (JointStateHook), are encoded as they come and logged in batches every
`batch_s` of robot time (no exchange of its own). The file is written chunk by chunk
(arborist.recording.writer), so a killed run leaves it readable up to the last chunk, under
half a second before it died. The skills' detections, camera and planned paths come through
the publisher methods (the run's `context.view` hands them on), so a run without a live view
records them too.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import orjson

from arborist.drivers.telemetry import BATCH_ROWS, take_appended
from arborist.recording import channels as ch
from arborist.recording import joint_state
from arborist.recording.writer import McapLog, time_ns

BATCH_S = 0.25
"""Robot time (s) between batches of joint-state messages logged."""
OBJECTS_EVERY_S = 0.1
"""How often the simulated world's object poses are compared for changes (robot time, s)."""

_NUMPY = orjson.OPT_SERIALIZE_NUMPY


def _dumps(value: Any) -> bytes:
    return orjson.dumps(value, option=_NUMPY, default=_jsonable)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, set | frozenset | tuple):
        return list(value)
    return repr(value)


def file_digest(path: str | Path) -> str | None:
    """The SHA-256 (hex) of a file's contents, or None if it cannot be read."""
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


class JointStateHook:
    """The robot's telemetry hook while recording: every exchange becomes an /arm/joint_state
    message at once, while its Status is fresh in the cache, and flush() logs them in a batch.

    (Encoding a batch later, from Status objects gone cold, took 15 % more of the recorder's
    time with the run's memory traffic in between.) Of exchanges at the same robot instant
    (on the lockstep simulator a skill's status read right after the poll, often after a new
    setpoint) only the last is logged: they read the same state, and it has the newest setpoint
    (a third of a sort run's exchanges). record() runs in the link's poller thread on a threaded
    link, flush() in the run's: the append and the slice-and-delete are atomic, so nothing is
    lost or logged twice. However long nobody flushes (no tick yet, a long blocking call),
    record() flushes itself every BATCH_ROWS exchanges, so the pending messages stay bounded.
    After close() it records nothing.
    """

    def __init__(self, log: McapLog):
        self.log = log
        self.last_status: Any = None
        """The newest state recorded (the run's robot state without an exchange)."""
        self.closed = False
        self._pending: list[tuple[float, bytes]] = []
        self._flush_lock = threading.Lock()

    def record(self, setpoint_rad: np.ndarray | None, status: Any) -> None:
        """One exchange: the setpoint in force (rad, None before the first) and the state read."""
        if not self.closed:
            pending = self._pending
            pending.append((status.time_s, joint_state.encode(setpoint_rad, status)))
            self.last_status = status
            if len(pending) >= BATCH_ROWS:
                self.flush()

    def flush(self) -> None:
        """Log the pending messages (in order: one flush at a time, whichever thread calls)."""
        with self._flush_lock:
            batch = take_appended(self._pending)
            if not batch:
                return
            out = []
            last = len(batch) - 1
            for k, (t, data) in enumerate(batch):
                if k < last and batch[k + 1][0] == t:
                    continue
                out.append((time_ns(t), data))
            self.log.add_many(ch.JOINT_STATE, out)

    def close(self) -> None:
        """Log what is pending and record nothing more (idempotent)."""
        self.flush()
        self.closed = True


class _Fork:
    """A telemetry hook that feeds the recorder and the hook the robot already had."""

    def __init__(self, ours: JointStateHook, theirs: Any):
        self.ours, self.theirs = ours, theirs

    def record(self, setpoint_rad: Any, status: Any) -> None:
        self.ours.record(setpoint_rad, status)
        self.theirs.record(setpoint_rad, status)

    def close(self) -> None:
        self.theirs.close()


class RunRecorder:
    """Records a run into one MCAP file (see the module doc); a tick observer with close().

    path: the .mcap file (its folder is created). live: a live-plot server
    (arborist.recording.live.LiveServer) that receives every message too. batch_s: robot time
    between batches of joint states logged (default BATCH_S; a live server wants them sooner).
    """

    def __init__(self, path: str | Path, *, live: Any = None, batch_s: float | None = None):
        self.path = Path(path)
        self.live = live
        self.log = McapLog(self.path, context=None if live is None else live.context)
        if batch_s is None:
            batch_s = BATCH_S if live is None else live.batch_s
        self.batch_s = float(batch_s)
        self.telemetry = JointStateHook(self.log)
        self._robot: Any = None
        self._previous_hook: Any = None
        self._index: Any = None
        self._runner: Any = None
        self._loops: list[Any] = []
        self._object: Any = ()
        self._world: Any = None
        self._poses: dict[str, tuple] = {}
        self._objects_at = -np.inf
        self._batched_at = 0.0
        self._last_t = 0.0
        self.ticks = 0
        #: the run report, written as the last message by close() when none is passed
        self.report: Any = None

    # ------------------------------------------------------------------ set-up
    def write_inputs(self, mission: Any, *, device: str, seed: int) -> None:
        """The run's inputs: mission, robot, world and camera files with their SHA-256."""
        files: dict[str, dict[str, Any]] = {}
        named = {
            "mission": getattr(mission, "path", None),
            "robot": getattr(mission, "robot_path", None),
            "world": getattr(mission, "world", None),
        }
        camera = getattr(mission, "camera", None)
        if isinstance(camera, dict):
            for key in ("model", "calibration"):
                named[f"camera_{key}"] = camera.get(key)
        elif isinstance(camera, str | Path):
            named["camera_calibration"] = camera
        base = Path(named["mission"]).parent if named["mission"] else Path.cwd()
        for key, value in named.items():
            if isinstance(value, str | Path):
                path = (base / Path(value)).resolve()
                files[key] = {"path": str(path), "sha256": file_digest(path)}
        message = {
            "format": ch.FORMAT,
            "version": ch.FORMAT_VERSION,
            "mission": str(getattr(mission, "name", "")),
            "device": str(device),
            "seed": int(seed),
            "rate_hz": float(getattr(mission, "rate_hz", 0.0)),
            "files": files,
        }
        self.log.add(ch.INPUTS, 0, _dumps(message))

    def attach(self, robot: Any) -> None:
        """Become the robot's telemetry hook (beside the one it had); close() puts it back."""
        self._robot = robot
        self._previous_hook = robot.telemetry
        robot.telemetry = (
            self.telemetry if robot.telemetry is None else _Fork(self.telemetry, robot.telemetry)
        )

    def last_status(self) -> Any:
        """The newest robot state recorded (None before the first exchange)."""
        return self.telemetry.last_status

    def follow_runner(self, runner: Any) -> None:
        """The run's Runner: its numbering is the tree layout; its for_each loops are watched."""
        self._runner = runner
        self._write_layout(runner.index)

    def follow_world(self, world: Any) -> None:
        """Record this arborist.world World: its table and bins now, its objects as they move."""
        from arborist.view.world_state import bins_from, table_from

        self._world = world
        scene = {
            "table": asdict(table_from(world.table)),
            "bins": [asdict(b) for b in bins_from(world.bins)],
        }
        self.log.add(ch.WORLD_SCENE, time_ns(self._last_t), _dumps(scene))
        self._record_objects(self._last_t, force=True)

    # ------------------------------------------------------------------ per tick
    def __call__(self, snapshot: Any) -> None:
        """Record one tick: its status changes, a new current object, moved objects."""
        t = float(snapshot.time_s)
        self._last_t = t
        self.ticks += 1
        index = getattr(snapshot, "index", None)
        if index is not self._index and index is not None:
            self._write_layout(index)
        changes = getattr(snapshot, "changes", None)
        if changes is None and index is None:
            changes = self._changes_from_root(snapshot)
        if changes:
            self._write_changes(snapshot.tick, t, changes)
            if self._loops:
                self._record_object(t)
        if self._world is not None and t - self._objects_at >= OBJECTS_EVERY_S:
            self._record_objects(t)
        if t - self._batched_at >= self.batch_s:
            self._batched_at = t
            self.telemetry.flush()

    def _write_layout(self, index: Any) -> None:
        self._index = index
        rows = []
        for i, node in enumerate(index.nodes):
            rows.append(
                {
                    "index": i,
                    "name": str(node.name),
                    "type": str(getattr(node, "arborist_type", type(node).__name__)),
                    "class": type(node).__name__,
                    "where": str(getattr(node, "arborist_mark", "") or ""),
                    "depth": index.depth[i],
                    "parent": index.parent[i],
                }
            )
        self._loops = [n for n in index.nodes if getattr(n, "arborist_type", "") == "for_each"]
        self.log.add(ch.TREE_LAYOUT, time_ns(self._last_t), _dumps({"nodes": rows}))

    def _write_changes(self, tick: int, t: float, changes: Iterable[tuple[int, Any]]) -> None:
        items = [{"node": i, "status": s.value} for i, s in changes]
        message = {"tick": tick, "t_s": t, "changes": items}
        self.log.add(ch.TREE_STATUS, time_ns(t), orjson.dumps(message))

    def _changes_from_root(self, snapshot: Any) -> list[tuple[int, Any]]:
        """For a snapshot without `changes` (an older caller): diff the whole tree."""
        from arborist.mission.run import TreeIndex

        if self._index is None or self._index.nodes[0] is not snapshot.root:
            self._write_layout(TreeIndex(snapshot.root))
            self._shown: list[Any] = [None] * len(self._index)
        out = []
        for i, node in enumerate(self._index.nodes):
            if self._shown[i] is not node.status:
                self._shown[i] = node.status
                out.append((i, node.status))
        return out

    def _record_object(self, t: float) -> None:
        """A for_each loop's current item (by its `id`), when it changed."""
        current = None
        for loop in self._loops:
            if loop.status.value == "RUNNING":
                try:
                    item = loop.item
                except Exception:  # nothing stored under the loop's key yet
                    item = None
                if isinstance(item, dict):
                    current = str(item.get("id", "?"))
                elif item is not None:
                    current = str(item)
        if current != self._object:
            self._object = current
            self.log.add(ch.TREE_OBJECT, time_ns(t), orjson.dumps({"t_s": t, "object": current}))

    def _record_objects(self, t: float, force: bool = False) -> None:
        """The world's objects whose position or grip changed since the last look."""
        self._objects_at = t
        moved = []
        poses = self._poses
        for i, item in enumerate(self._world.objects):
            position = item.position_m.tolist()
            key = (*position, item.held)
            name = str(getattr(item, "name", i))
            if force or poses.get(name) != key:
                poses[name] = key
                moved.append(
                    {
                        "id": name,
                        "colour": item.colour,
                        "position_m": [*position, 0.0, 0.0, 0.0][:3],
                        "size_m": float(item.size_m),
                        "height_m": float(item.height_m),
                        "shape": str(item.shape),
                        "held": bool(item.held),
                    }
                )
        if moved:
            self.log.add(ch.WORLD_OBJECTS, time_ns(t), _dumps({"t_s": t, "objects": moved}))

    # ------------------------------------------------------------------ publisher
    def publish_detections(self, detections: Iterable[Any]) -> None:
        """What vision found (arborist.view.Detection records)."""
        items = [
            {"position_m": [float(v) for v in d.position_m], "colour": str(d.colour)}
            for d in detections
        ]
        t = self._now()
        self.log.add(ch.DETECTIONS, time_ns(t), _dumps({"t_s": t, "detections": items}))

    def publish_tracks(self, tracks: Iterable[Any], time_s: float) -> None:
        """The tracker's tracks (arborist.vision.Track) after the frame captured at time_s."""
        items = [
            {
                "id": int(track.id),
                "colour": str(track.colour),
                "position_m": [float(v) for v in track.position_m],
                "velocity_m_s": [float(v) for v in track.velocity_m_s],
                "lost_frames": int(track.lost_frames),
            }
            for track in tracks
        ]
        t = float(time_s)
        self.log.add(ch.TRACKS, time_ns(t), _dumps({"t_s": t, "tracks": items}))

    def publish_trajectory(self, points_m: Any) -> None:
        """A planned tool path (N, 3) m."""
        t = self._now()
        points = np.asarray(points_m, dtype=float).reshape(-1, 3)
        self.log.add(ch.PATH, time_ns(t), _dumps({"t_s": t, "points_m": points}))

    def publish_camera(self, camera: Any) -> None:
        """The camera (a CameraState or a vision PinholeCamera)."""
        from arborist.view.world_state import camera_from

        state = camera_from(camera)
        message = {
            "pose": np.asarray(state.pose, dtype=float),
            "matrix": np.asarray(state.matrix, dtype=float),
            "width_px": int(state.width_px),
            "height_px": int(state.height_px),
        }
        self.log.add(ch.CAMERA, time_ns(self._now()), _dumps(message))

    def object_event(self, event: str, object_id: str, fields: dict[str, Any]) -> None:
        """A run report call about an object (the report's listener)."""
        t = self._now()
        message = {"t_s": t, "object": str(object_id), "event": event, "fields": fields}
        self.log.add(ch.OBJECT_EVENT, time_ns(t), _dumps(message))

    def _now(self) -> float:
        robot = self._robot
        if robot is not None:
            try:
                return float(robot.now())
            except Exception:  # a closed robot: the last tick's time
                pass
        return self._last_t

    # ------------------------------------------------------------------ end
    def close(self, report: Any = None) -> None:
        """Record what is pending and the report (a RunReport), finish the file, unhook."""
        if self.log.closed:
            return
        try:
            if self._runner is not None:
                final = self._runner.changes_since_tick()
                if final:
                    self._write_changes(self._runner.ticks, self._now(), final)
            self.telemetry.flush()
            report = report if report is not None else self.report
            if report is not None:
                document = report.to_dict() if hasattr(report, "to_dict") else report
                self.log.add(ch.REPORT, time_ns(self._now()), _dumps(document))
        finally:
            self.telemetry.close()
            if self._robot is not None:
                self._robot.telemetry = self._previous_hook
            self.log.close()
            if self.live is not None:
                self.live.close()

    def __enter__(self) -> RunRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ViewFanout:
    """What the run's skills see as `context.view`: publishing goes to the recorder and, when
    there is one, the live view; anything else is the live view's (e.g. `url`)."""

    def __init__(self, recorder: RunRecorder, live: Any = None):
        self.recorder = recorder
        self.live = live

    def publish_detections(self, detections: Iterable[Any]) -> None:
        detections = tuple(detections)
        self.recorder.publish_detections(detections)
        if self.live is not None:
            self.live.publish_detections(detections)

    def publish_tracks(self, tracks: Iterable[Any], time_s: float) -> None:
        """Recorded only: the live view shows the arm following, not the filter's state."""
        self.recorder.publish_tracks(tracks, time_s)

    def publish_trajectory(self, points_m: Any) -> None:
        self.recorder.publish_trajectory(points_m)
        if self.live is not None:
            self.live.publish_trajectory(points_m)

    def publish_camera(self, camera: Any) -> None:
        self.recorder.publish_camera(camera)
        if self.live is not None:
            self.live.publish_camera(camera)

    def follow_world(self, world: Any) -> None:
        self.recorder.follow_world(world)
        if self.live is not None:
            self.live.follow_world(world)

    def __getattr__(self, name: str) -> Any:
        if self.live is None:
            raise AttributeError(f"no live view in this run: no attribute {name!r}")
        return getattr(self.live, name)
