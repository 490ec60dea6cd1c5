"""Reading a run's MCAP recording back: every channel as arrays or lists, in time order.

    log = load_run("runs/sort-sim-0")       # or the .json report or the .mcap file itself
    log.telemetry.q_rad                     # (n, 3) rad, as arborist.drivers.Telemetry
    log.tree_events                         # TreeEvent(tick, t_s, node, status), in order
    log.report["outcome"]

A file cut short (a killed run: no summary, maybe half a chunk at the end) is read up to its
last whole chunk, and `log.complete` is False. Anything else that is not a recording of this
format is a RecordingError naming the file and what is wrong; never a traceback.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from arborist.drivers.telemetry import COLUMNS, Telemetry, _arrays
from arborist.recording import channels as ch
from arborist.recording import joint_state
from arborist.recording.files import run_files

RECORD_LIMIT_BYTES = 256 << 20
"""The largest record read (a chunk is a record): more is a damaged or foreign file."""


class RecordingError(ValueError):
    """A recording cannot be read; the message names the file and the problem."""


@dataclass(frozen=True)
class TreeEvent:
    """One node's new status: tick, robot time (s), node number (layout index), status name."""

    tick: int
    t_s: float
    node: int
    status: str


@dataclass
class RunLog:
    """A run recording, read. Times are robot time in s; lists are in time order."""

    path: Path
    complete: bool
    inputs: dict[str, Any] | None = None
    telemetry: Telemetry = field(default_factory=lambda: _arrays(np.zeros((0, len(COLUMNS)))))
    layout: list[dict[str, Any]] = field(default_factory=list)
    tree_events: list[TreeEvent] = field(default_factory=list)
    current_object: list[tuple[float, str | None]] = field(default_factory=list)
    detections: list[tuple[float, list[dict[str, Any]]]] = field(default_factory=list)
    tracks: list[tuple[float, list[dict[str, Any]]]] = field(default_factory=list)
    paths: list[tuple[float, np.ndarray]] = field(default_factory=list)
    object_events: list[dict[str, Any]] = field(default_factory=list)
    camera: dict[str, Any] | None = None
    world_scene: dict[str, Any] | None = None
    world_objects: list[tuple[float, list[dict[str, Any]]]] = field(default_factory=list)
    report: dict[str, Any] | None = None
    counts: dict[str, int] = field(default_factory=dict)
    damage: str = ""

    @property
    def end_s(self) -> float:
        """The last recorded robot time, s (0 for an empty recording)."""
        ends = [float(self.telemetry.time_s[-1])] if len(self.telemetry) else []
        ends += [e.t_s for e in self.tree_events[-1:]]
        return max(ends, default=0.0)

    @property
    def empty(self) -> bool:
        """Nothing to play or plot: no joint state and no tree status."""
        return not len(self.telemetry) and not self.tree_events


def recording_path(run: str | Path) -> Path:
    """The .mcap file of a run given by its report path, recording path or stem."""
    path = Path(run)
    return path if path.suffix == ".mcap" else run_files(path).recording


def load_run(run: str | Path) -> RunLog:
    """Read a run's recording (report path, .mcap path or stem); RecordingError if unreadable."""
    path = recording_path(run)
    try:
        stream = path.open("rb")
    except OSError as error:
        raise RecordingError(f"{path}: cannot read: {error.strerror or error}") from None
    with stream:
        return _read(path, stream)


def _read(path: Path, stream: Any) -> RunLog:
    from mcap.exceptions import McapError
    from mcap.records import Channel, Footer, Message, Schema
    from mcap.stream_reader import StreamReader

    reader = StreamReader(stream, validate_crcs=True, record_size_limit=RECORD_LIMIT_BYTES)
    channels: dict[int, str] = {}
    encodings: dict[str, str] = {}
    by_topic: dict[str, list[bytes]] = {}
    complete = False
    damage = ""
    records = reader.records
    while True:
        try:
            record = next(records)
        except StopIteration:
            break
        except McapError as error:
            if "magic" in str(error).lower() and not channels:
                raise RecordingError(f"{path}: not an MCAP file ({error})") from None
            damage = f"cut short or damaged after the last whole chunk ({error})"
            break
        except Exception as error:  # the mcap parser's struct, zstd, lz4 errors: damaged bytes
            if not channels:
                raise RecordingError(f"{path}: not a readable MCAP file ({error})") from None
            damage = f"damaged after the last whole chunk ({type(error).__name__}: {error})"
            break
        if isinstance(record, Schema):
            continue
        if isinstance(record, Channel):
            channels[record.id] = record.topic
            encodings[record.topic] = record.message_encoding
        elif isinstance(record, Message):
            topic = channels.get(record.channel_id)
            if topic is None:
                raise RecordingError(f"{path}: a message on unknown channel {record.channel_id}")
            by_topic.setdefault(topic, []).append(record.data)
        elif isinstance(record, Footer):
            complete = True
    if ch.INPUTS.topic not in by_topic and ch.JOINT_STATE.topic not in channels.values():
        raise RecordingError(f"{path}: not an arborist run recording (no {ch.INPUTS.topic})")
    log = RunLog(path=path, complete=complete, damage=damage)
    log.counts = {topic: len(items) for topic, items in by_topic.items()}
    _fill(log, by_topic, encodings)
    return log


def _decode(path: Path, topic: str, items: list[bytes]) -> list[dict[str, Any]]:
    out = []
    for number, data in enumerate(items, start=1):
        try:
            value = json.loads(data)
        except (ValueError, RecursionError) as error:
            raise RecordingError(f"{path}: {topic} message {number}: not JSON ({error})") from None
        if not isinstance(value, dict):
            raise RecordingError(f"{path}: {topic} message {number}: expected a JSON object")
        spec = ch.BY_TOPIC.get(topic)
        missing = [k for k in (spec.required if spec else ()) if k not in value]
        if missing:
            raise RecordingError(f"{path}: {topic} message {number}: missing {', '.join(missing)}")
        out.append(value)
    return out


def _number(value: Any, where: str) -> float:
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RecordingError(f"{where}: expected a number, got {value!r}")
    return float(value)


def _joint_states(path: Path, items: list[bytes], encoding: str) -> np.ndarray:
    """The /arm/joint_state messages as telemetry rows: CDR (format 2), or JSON (format 1)."""
    topic = ch.JOINT_STATE.topic
    if encoding == "cdr":
        try:
            return joint_state.telemetry_table(joint_state.decode(items))
        except ValueError as error:
            raise RecordingError(f"{path}: {topic} {error}") from None
    if encoding != "json":
        raise RecordingError(f"{path}: {topic} is {encoding!r}, not CDR or JSON")
    rows = []
    for number, m in enumerate(_decode(path, topic, items), start=1):
        where = f"{path}: {ch.JOINT_STATE.topic} message {number}"
        try:
            setpoint = m["setpoint_rad"] if m["setpoint_rad"] is not None else [None] * 3
            row = [_number(m["t_s"], where)]
            for key, values in (
                ("setpoint_rad", setpoint),
                ("q_rad", m["q_rad"]),
                ("qd_rad_s", m["qd_rad_s"]),
                ("torque_nm", m["torque_nm"]),
            ):
                if not isinstance(values, list) or len(values) != 3:
                    raise RecordingError(f"{where}: {key} must be 3 numbers, got {values!r}")
                row += [_number(v, f"{where}: {key}") for v in values]
            row += [_number(m["gripper_opening"], where), _number(m["flags"], where)]
        except TypeError as error:
            raise RecordingError(f"{where}: {error}") from None
        rows.append(row)
    return np.array(rows, dtype=float).reshape(-1, len(COLUMNS))


def _fill(log: RunLog, by_topic: dict[str, list[bytes]], encodings: dict[str, str]) -> None:
    path = log.path

    def messages(spec: ch.ChannelSpec) -> list[dict[str, Any]]:
        return _decode(path, spec.topic, by_topic.get(spec.topic, []))

    inputs = messages(ch.INPUTS)
    log.inputs = inputs[0] if inputs else None
    topic = ch.JOINT_STATE.topic
    table = _joint_states(path, by_topic.get(topic, []), encodings.get(topic, "cdr"))
    if len(table) > 1 and np.any(np.diff(table[:, 0]) < 0):
        table = table[np.argsort(table[:, 0], kind="stable")]
    log.telemetry = _arrays(table)
    layouts = messages(ch.TREE_LAYOUT)
    if layouts:
        nodes = layouts[-1]["nodes"]
        if not isinstance(nodes, list) or not all(isinstance(n, dict) for n in nodes):
            raise RecordingError(f"{path}: {ch.TREE_LAYOUT.topic}: nodes must be a list of objects")
        log.layout = nodes
    count = len(log.layout)
    for number, m in enumerate(messages(ch.TREE_STATUS), start=1):
        where = f"{path}: {ch.TREE_STATUS.topic} message {number}"
        t = _number(m["t_s"], where)
        changes = m["changes"]
        if not isinstance(changes, list):
            raise RecordingError(f"{where}: changes must be a list")
        for change in changes:
            node = change.get("node") if isinstance(change, dict) else None
            status = change.get("status") if isinstance(change, dict) else None
            if isinstance(node, bool) or not isinstance(node, int) or not 0 <= node < count:
                raise RecordingError(f"{where}: node {node!r} is not in the tree layout")
            if status not in ("RUNNING", "SUCCESS", "FAILURE", "INVALID"):
                raise RecordingError(f"{where}: unknown status {status!r}")
            log.tree_events.append(TreeEvent(int(m["tick"]), t, node, status))
    log.current_object = [
        (_number(m["t_s"], path.name), m["object"]) for m in messages(ch.TREE_OBJECT)
    ]
    log.detections = [
        (_number(m["t_s"], path.name), m["detections"]) for m in messages(ch.DETECTIONS)
    ]
    log.tracks = [(_number(m["t_s"], path.name), m["tracks"]) for m in messages(ch.TRACKS)]
    log.paths = [
        (_number(m["t_s"], path.name), np.asarray(m["points_m"], dtype=float).reshape(-1, 3))
        for m in messages(ch.PATH)
    ]
    log.object_events = messages(ch.OBJECT_EVENT)
    cameras = messages(ch.CAMERA)
    log.camera = cameras[-1] if cameras else None
    scenes = messages(ch.WORLD_SCENE)
    log.world_scene = scenes[-1] if scenes else None
    log.world_objects = [
        (_number(m["t_s"], path.name), m["objects"]) for m in messages(ch.WORLD_OBJECTS)
    ]
    reports = messages(ch.REPORT)
    log.report = reports[-1] if reports else None
