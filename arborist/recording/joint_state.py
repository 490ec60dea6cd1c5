"""/arm/joint_state messages in ROS 2 CDR: a fixed 120-byte layout, encoded and decoded here.

A sort run on the simulator logs about 6 500 of them, one per state exchange. As JSON each took
one dict, four lists and an orjson call; as CDR a message is the bytes of the numbers joined, a
third of the size, in half the time (the SDK's log and compression included), and a batch of
them decodes in one numpy call. Foxglove and
PlotJuggler decode ros2msg/CDR channels from the definition stored in the file, as they do for
every ROS 2 bag; the message paths are the same as the JSON channel's were
(`/arm/joint_state.q_rad[0]`).

Layout (little-endian CDR: a 4-byte encapsulation header, then each field aligned to its size
from the first byte after the header; fixed-size arrays carry no length):

    offset  field            type
         0  t_s              float64        robot time, s
         8  q_rad            float64[3]     joint angles
        32  qd_rad_s         float64[3]     joint velocities
        56  torque_nm        float64[3]     load-cell torques
        80  setpoint_rad     float64[3]     the setpoint in force, NaN before the first
       104  gripper_opening  float64        0 closed .. 1 open
       112  flags            uint32         the status flags (arborist.drivers.status)
"""

from __future__ import annotations

import struct
from typing import Any

import numpy as np

from arborist.drivers.telemetry import COLUMNS

SCHEMA_NAME = "arborist/msg/JointState"
DEFINITION = """\
# One state exchange with the arm (arborist). Units are in the field names.
float64 t_s
float64[3] q_rad
float64[3] qd_rad_s
float64[3] torque_nm
# the setpoint in force: NaN before the first
float64[3] setpoint_rad
# 0 closed .. 1 open
float64 gripper_opening
uint32 flags
"""
HEADER = b"\x00\x01\x00\x00"
"""CDR encapsulation: little-endian plain CDR (CDR_LE), no options."""

_FIELDS = (  # name, numpy type, offset in the message (bytes)
    ("header", "V4", 0),
    ("t_s", "<f8", 4),
    ("q_rad", ("<f8", 3), 12),
    ("qd_rad_s", ("<f8", 3), 36),
    ("torque_nm", ("<f8", 3), 60),
    ("setpoint_rad", ("<f8", 3), 84),
    ("gripper_opening", "<f8", 108),
    ("flags", "<u4", 116),
)
DTYPE = np.dtype(
    {
        "names": [name for name, _, _ in _FIELDS],
        "formats": [kind for _, kind, _ in _FIELDS],
        "offsets": [offset for _, _, offset in _FIELDS],
        "itemsize": 120,
    }
)
SIZE = DTYPE.itemsize
_TIME = struct.Struct("<d").pack
_TAIL = struct.Struct("<dI").pack
_NO_SETPOINT = np.full(3, np.nan).tobytes()


def encode(setpoint_rad: np.ndarray | None, status: Any) -> bytes:
    """One message from a state exchange: the setpoint in force (rad, or None) and the
    drivers' Status it read (float64 arrays of 3: q, qd, torque)."""
    return b"".join(
        (
            HEADER,
            _TIME(status.time_s),
            status.q.tobytes(),
            status.qd.tobytes(),
            status.torque.tobytes(),
            _NO_SETPOINT if setpoint_rad is None else setpoint_rad.tobytes(),
            _TAIL(status.gripper_opening, status.flags),
        )
    )


def decode(messages: list[bytes]) -> np.ndarray:
    """Messages -> a structured array of DTYPE; ValueError naming the first bad message (its
    number, from 1) when one has the wrong size or encapsulation."""
    for number, data in enumerate(messages, start=1):
        if len(data) != SIZE:
            raise ValueError(f"message {number}: expected {SIZE} bytes of CDR, got {len(data)}")
        if data[:4] != HEADER:
            raise ValueError(
                f"message {number}: expected little-endian CDR (header {HEADER.hex(' ')}), got "
                f"header {bytes(data[:4]).hex(' ')}"
            )
    return np.frombuffer(b"".join(messages), dtype=DTYPE)


def telemetry_table(states: np.ndarray) -> np.ndarray:
    """Decoded messages -> rows in the drivers' telemetry column order (arborist.drivers.
    telemetry.COLUMNS: time, setpoint, q, qd, torque, gripper opening, flags)."""
    return np.column_stack(
        [
            states["t_s"],
            states["setpoint_rad"],
            states["q_rad"],
            states["qd_rad_s"],
            states["torque_nm"],
            states["gripper_opening"],
            states["flags"].astype(float),
        ]
    ).reshape(-1, len(COLUMNS))
