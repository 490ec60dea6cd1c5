"""Telemetry: every state exchange as one CSV row (seed section 3 keeps its data as CSV).

Columns carry their units: time_s, setpoint sp0_rad..sp2_rad, positions q0_rad.., velocities
qd0_rad_s.., load-cell torques tau0_nm.., gripper_opening (0..1) and the raw status flags.
`load_telemetry` reads a file back into arrays and names file, line and column on bad input.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import IO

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


class TelemetryRecorder:
    """Records exchanges to a CSV file (if `path` is given) and/or keeps them in memory.

    `record` is called by the driver after every state exchange; writes go through a buffered file
    so the control exchange does not wait on the disk. Close it (or the robot) to flush.
    """

    def __init__(self, path: str | Path | None = None, *, keep: bool | None = None):
        self.path = Path(path) if path is not None else None
        self.keep = (path is None) if keep is None else keep
        self.rows: list[tuple[float, ...]] = []
        self._file: IO[str] | None = None
        self._writer = None
        if self.path is not None:
            self._file = self.path.open("w", newline="", encoding="utf-8", buffering=1 << 16)
            self._writer = csv.writer(self._file)
            self._writer.writerow(COLUMNS)

    def record(self, setpoint_rad: np.ndarray | None, status: Status) -> None:
        """Append one exchange: the setpoint in force (NaN if none yet) and the state read back."""
        sp = (math.nan,) * JOINTS if setpoint_rad is None else tuple(map(float, setpoint_rad))
        row = (
            status.time_s,
            *sp,
            *map(float, status.q),
            *map(float, status.qd),
            *map(float, status.torque),
            status.gripper_opening,
            status.flags,
        )
        if self.keep:
            self.rows.append(row)
        if self._writer is not None:
            self._writer.writerow([repr(v) if isinstance(v, float) else v for v in row])

    def telemetry(self) -> Telemetry:
        """The rows kept in memory, as arrays."""
        return _arrays(np.array(self.rows, dtype=float).reshape(-1, len(COLUMNS)))

    def flush(self) -> None:
        """Push buffered rows to the file."""
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        """Flush and close the file (idempotent)."""
        if self._file is not None:
            self._file.close()
            self._file = None
            self._writer = None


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
