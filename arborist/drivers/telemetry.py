"""Telemetry: the drivers' hook that sees every state exchange, kept in batches.

A driver calls `recorder.record(setpoint_rad, status)` after every exchange (on a threaded link,
from its poller thread). That call only appends the two references to a pending batch (the
Status is immutable and a new setpoint array replaces the old one, so nothing is copied); the
batch is turned into rows later, in one go: by `flush()` (the run's recorder calls it between
ticks), when `batch_rows` are pending, or at close. Rows then go to the CSV file (if `path`),
to memory (if `keep`) and to `on_batch` (the run recording's encoder), so no exchange waits on
a file or an encoder.

CSV columns carry their units: time_s, setpoint sp0_rad..sp2_rad, positions q0_rad.., velocities
qd0_rad_s.., load-cell torques tau0_nm.., gripper_opening (0..1) and the raw status flags.
`load_telemetry` reads a file back into arrays and names file, line and column on bad input.
"""

from __future__ import annotations

import csv
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from arborist.drivers.status import Status

JOINTS = 3
COLUMNS: tuple[str, ...] = (
    "time_s",
    *(f"sp{j}_rad" for j in range(JOINTS)),
    *(f"q{j}_rad" for j in range(JOINTS)),
    *(f"qd{j}_rad_s" for j in range(JOINTS)),
    *(f"tau{j}_nm" for j in range(JOINTS)),
    "gripper_opening",
    "flags",
)
#: pending exchanges that make a batch is flushed from the recording thread itself
BATCH_ROWS = 4096

Sample = tuple[np.ndarray | None, Status]
"""One exchange as recorded: the setpoint in force (None before the first) and the state."""


class TelemetryError(ValueError):
    """A telemetry file cannot be read; the message names the file, line and column."""


@dataclass(frozen=True)
class Telemetry:
    """A recorded run as arrays: time_s (n,), setpoint_rad, q_rad, qd_rad_s, torque_nm (n, 3),
    gripper_opening (n,) and flags (n,) ints."""

    time_s: np.ndarray
    setpoint_rad: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    torque_nm: np.ndarray
    gripper_opening: np.ndarray
    flags: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def table(self) -> np.ndarray:
        """The samples as one (n, len(COLUMNS)) float array in column order."""
        return np.column_stack(
            (
                self.time_s,
                self.setpoint_rad,
                self.q_rad,
                self.qd_rad_s,
                self.torque_nm,
                self.gripper_opening,
                self.flags.astype(float),
            )
        ).reshape(-1, len(COLUMNS))


def samples_table(samples: Sequence[Sample]) -> np.ndarray:
    """Exchanges as one (n, len(COLUMNS)) float array in column order (NaN setpoint if none)."""
    nan3 = [math.nan] * JOINTS
    rows = [
        [
            status.time_s,
            *(nan3 if setpoint is None else setpoint.tolist()),
            *status.q.tolist(),
            *status.qd.tolist(),
            *status.torque.tolist(),
            status.gripper_opening,
            status.flags,
        ]
        for setpoint, status in samples
    ]
    return np.array(rows, dtype=float).reshape(-1, len(COLUMNS))


def take_appended(pending: list[Any]) -> list[Any]:
    """Remove and return what is in `pending` now, safely against another thread appending.

    Lock-free against the appending thread: list slicing and deleting are atomic, and what is
    appended meanwhile lands after the items taken, for the next call. Callers that take from
    more than one thread hold a lock of their own around it.
    """
    n = len(pending)
    taken = pending[:n]
    del pending[:n]
    return taken


class TelemetryRecorder:
    """The drivers' telemetry hook: batches of exchanges to a CSV file, memory and/or a callback.

    path: a CSV file written batch by batch. keep: keep the rows in memory for `telemetry()`
    (default: when there is no path). on_batch: called with each batch of `Sample`s, in the
    thread that flushes. `last_status` is the newest state recorded (no exchange to read it).
    Close it (or the robot) to flush the rest.
    """

    def __init__(
        self,
        path: str | Path | None = None,
        *,
        keep: bool | None = None,
        on_batch: Callable[[list[Sample]], None] | None = None,
        batch_rows: int = BATCH_ROWS,
    ):
        self.path = Path(path) if path is not None else None
        self.keep = (path is None and on_batch is None) if keep is None else keep
        self.on_batch = on_batch
        self.batch_rows = int(batch_rows)
        self.rows: list[np.ndarray] = []
        self.last_status: Status | None = None
        self._pending: list[Sample] = []
        self._flushed = 0
        self._flush_lock = threading.Lock()
        self._file: IO[str] | None = None
        self._writer = None
        if self.path is not None:
            self._file = self.path.open("w", newline="", encoding="utf-8", buffering=1 << 16)
            self._writer = csv.writer(self._file)
            self._writer.writerow(COLUMNS)

    def record(self, setpoint_rad: np.ndarray | None, status: Status) -> None:
        """Append one exchange: the setpoint in force (None if none yet) and the state read back."""
        pending = self._pending
        pending.append((setpoint_rad, status))
        self.last_status = status
        if len(pending) >= self.batch_rows:
            self.flush()

    @property
    def count(self) -> int:
        """Exchanges recorded so far."""
        return self._flushed + len(self._pending)

    def flush(self) -> None:
        """Hand the pending exchanges on: to on_batch, memory and the file (flushed)."""
        with self._flush_lock:
            batch = take_appended(self._pending)
            if not batch:
                return
            self._flushed += len(batch)
            if self.on_batch is not None:
                self.on_batch(batch)
            if self.keep or self._writer is not None:
                table = samples_table(batch)
                if self.keep:
                    self.rows.append(table)
                if self._writer is not None:
                    self._writer.writerows(_csv_rows(table))
                    self._file.flush()

    def telemetry(self) -> Telemetry:
        """The rows kept in memory (after flushing what is pending), as arrays."""
        self.flush()
        tables = [t for t in self.rows if len(t)]
        table = np.concatenate(tables) if tables else np.zeros((0, len(COLUMNS)))
        return _arrays(table)

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        self.flush()
        if self._file is not None:
            self._file.close()
            self._file = None
            self._writer = None


def _csv_rows(table: np.ndarray) -> list[list[str | int]]:
    rows = []
    for values in table.tolist():
        cells: list[str | int] = [repr(v) for v in values[:-1]]
        cells.append(int(values[-1]))
        rows.append(cells)
    return rows


def write_csv(path: str | Path, telemetry: Telemetry) -> Path:
    """Write telemetry as the CSV `load_telemetry` reads (header COLUMNS)."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(COLUMNS)
        writer.writerows(_csv_rows(telemetry.table()))
    return path


def _arrays(table: np.ndarray) -> Telemetry:
    j = JOINTS
    return Telemetry(
        time_s=table[:, 0].copy(),
        setpoint_rad=table[:, 1 : 1 + j].copy(),
        q_rad=table[:, 1 + j : 1 + 2 * j].copy(),
        qd_rad_s=table[:, 1 + 2 * j : 1 + 3 * j].copy(),
        torque_nm=table[:, 1 + 3 * j : 1 + 4 * j].copy(),
        gripper_opening=table[:, 1 + 4 * j].copy(),
        flags=table[:, 2 + 4 * j].astype(np.int64),
    )


def load_telemetry(path: str | Path) -> Telemetry:
    """Read a telemetry CSV written by `TelemetryRecorder`; TelemetryError on any bad cell."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise TelemetryError(f"{path}: cannot read telemetry: {error}") from None
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if header is None or tuple(header) != COLUMNS:
        raise TelemetryError(
            f"{path}:1: not an arborist telemetry header; expected {','.join(COLUMNS)}"
        )
    rows: list[list[float]] = []
    for line, cells in enumerate(reader, start=2):
        if len(cells) != len(COLUMNS):
            raise TelemetryError(
                f"{path}:{line}: expected {len(COLUMNS)} columns, got {len(cells)}"
            )
        row = []
        for name, cell in zip(COLUMNS, cells, strict=True):
            try:
                value = float(cell)
            except ValueError:
                raise TelemetryError(
                    f"{path}:{line}: column {name}: not a number: {cell!r}"
                ) from None
            if (math.isnan(value) and not name.startswith("sp")) or math.isinf(value):
                raise TelemetryError(f"{path}:{line}: column {name}: not finite: {cell!r}")
            if name == "flags" and (value != int(value) or value < 0):
                raise TelemetryError(f"{path}:{line}: column flags: not a bit field: {cell!r}")
            row.append(value)
        rows.append(row)
    return _arrays(np.array(rows, dtype=float).reshape(-1, len(COLUMNS)))
