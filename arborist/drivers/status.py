"""`Status`: one joint-state sample in SI units, and the decoder that builds it from raw slots."""

from __future__ import annotations

import functools

import msgspec
import numpy as np

from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.errors import MalformedReport
from arborist.drivers.spec import JOINTS
from arborist.units import JointUnits

_NO_JOINTS = (False, False, False)
MAX_FLAGS = 0xFFFF_FFFF
"""The flags are a 32-bit field (the recording stores them as uint32)."""


class Status(msgspec.Struct, frozen=True):
    """The arm's state at robot time `time_s`.

    q (rad), qd (rad/s) and torque (N·m, the load-cell reading: the torque each motor holds) are
    numpy arrays of 3. gripper_command is the last gripper command, 1 open .. 0 closed (the board
    has no jaw sensor); gripper_opening is the same number unless the robot description declares
    an opening sensor (`gripper: {feedback: opening_sensor}`), whose reading the board then reports
    in that slot. flags is the raw bitfield, decoded into watchdog_hold (the pose is held after
    host silence until a new setpoint), calibrated (home offsets valid), enabled (the drives
    follow the controller; clear: every servo at stop), and per joint encoder_fault (a bad
    encoder reading stopped that joint) and limit_stop (beyond a limit, drive toward it cut).
    """

    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    time_s: float
    gripper_opening: float
    flags: int
    watchdog_hold: bool
    uptime_s: float = 0.0
    calibrated: bool = True
    enabled: bool = True
    encoder_fault: tuple[bool, bool, bool] = _NO_JOINTS
    limit_stop: tuple[bool, bool, bool] = _NO_JOINTS
    gripper_command: float = 1.0

    def flag(self, name: str) -> bool:
        """Whether a flag named in the spec's `flags` (e.g. 'drive_saturated') is set."""
        bits = CODEC.spec.flags
        if name not in bits:
            raise KeyError(f"unknown status flag {name!r}; the spec defines {', '.join(bits)}")
        return bool(self.flags >> bits[name] & 1)

    @property
    def flag_names(self) -> tuple[str, ...]:
        """The names of the flags that are set."""
        return tuple(name for name, bit in CODEC.spec.flags.items() if self.flags >> bit & 1)


def joint_bits(flags: int, bits: tuple[int, ...]) -> tuple[bool, bool, bool]:
    """The per-joint booleans of a joint-indexed flag (bits of `name[0..2]`)."""
    return tuple(bool(flags >> bit & 1) for bit in bits)  # type: ignore[return-value]


def flag_decoder(codec: Codec):
    """A function flags -> dict of the Status flag fields, with the bit numbers from the spec."""
    spec_flags = codec.spec.flags
    watchdog = spec_flags["watchdog_hold"]
    calibrated = spec_flags["calibrated"]
    enabled = spec_flags["enabled"]
    fault = tuple(spec_flags[f"encoder_fault[{j}]"] for j in range(JOINTS))
    limit = tuple(spec_flags[f"limit_stop[{j}]"] for j in range(JOINTS))

    @functools.lru_cache(maxsize=1024)  # a board reports few distinct flag words
    def decode(flags: int) -> dict:
        return {
            "watchdog_hold": bool(flags >> watchdog & 1),
            "calibrated": bool(flags >> calibrated & 1),
            "enabled": bool(flags >> enabled & 1),
            "encoder_fault": joint_bits(flags, fault),
            "limit_stop": joint_bits(flags, limit),
        }

    return decode


class StatusDecoder:
    """Builds `Status` from the raw slots of a state reply (status or setpoint), fast."""

    def __init__(self, codec: Codec, units: JointUnits):
        slot = codec.slot_of
        self._q = np.array([slot("status", f"position[{j}]") for j in range(JOINTS)])
        self._qd = np.array([slot("status", f"velocity[{j}]") for j in range(JOINTS)])
        self._tau = np.array([slot("status", f"torque[{j}]") for j in range(JOINTS)])
        self._flags = slot("status", "flags")
        self._gripper = slot("status", "gripper_command")
        self._uptime = slot("status", "uptime")
        self._decode_flags = flag_decoder(codec)
        self.units = units
        self.flag_bits = dict(codec.spec.flags)
        # q, qd and torque in one affine map of nine gathered slots: si = raw[idx] * mul + add.
        self._idx = np.concatenate((self._q, self._qd, self._tau))
        ones = np.full(2 * JOINTS, units.rad_per_tick)
        self._mul = np.concatenate((ones, units.scale_nm_per_count))
        self._add = np.concatenate(
            (np.zeros(2 * JOINTS), -units.offset_counts * units.scale_nm_per_count)
        )

    def decode(self, values: tuple[float, ...] | np.ndarray, time_s: float) -> Status:
        """A Status from the 15 raw slot values of a state reply, sampled at robot time `time_s`."""
        raw = np.asarray(values)
        si = raw[self._idx] * self._mul + self._add
        flags = int(raw[self._flags])
        if flags != raw[self._flags] or not 0 <= flags <= MAX_FLAGS:
            raise MalformedReport(
                f"the status flags slot holds {float(raw[self._flags])!r}, not a bitfield (a "
                f"whole number 0 .. {MAX_FLAGS})"
            )
        gripper = float(raw[self._gripper])
        return Status(
            q=si[0:JOINTS],
            qd=si[JOINTS : 2 * JOINTS],
            torque=si[2 * JOINTS :],
            time_s=time_s,
            gripper_opening=gripper,
            flags=flags,
            uptime_s=float(raw[self._uptime]),
            gripper_command=gripper,
            **self._decode_flags(flags),  # a cached dict: read, never changed
        )
