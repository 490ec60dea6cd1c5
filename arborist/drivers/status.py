"""`Status`: one joint-state sample in SI units, and the decoder that builds it from raw slots."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.spec import JOINTS
from arborist.units import JointUnits


@dataclass(frozen=True)
class Status:
    """The arm's state at robot time `time_s`.

    q (rad), qd (rad/s) and torque (N·m, the load-cell reading: the torque each motor holds) are
    numpy arrays of 3; gripper_opening is 0 (closed) .. 1 (open); flags is the raw bitfield, with
    watchdog_hold decoded (the firmware holds the pose after host silence until a new setpoint).
    """

    q: np.ndarray
    qd: np.ndarray
    torque: np.ndarray
    time_s: float
    gripper_opening: float
    flags: int
    watchdog_hold: bool
    uptime_s: float = 0.0

    def flag(self, name: str) -> bool:
        """Whether a flag named in the spec's `flags` (e.g. 'torque_saturated') is set."""
        bits = CODEC.spec.flags
        if name not in bits:
            raise KeyError(f"unknown status flag {name!r}; the spec defines {', '.join(bits)}")
        return bool(self.flags >> bits[name] & 1)

    @property
    def flag_names(self) -> tuple[str, ...]:
        """The names of the flags that are set."""
        return tuple(name for name, bit in CODEC.spec.flags.items() if self.flags >> bit & 1)


class StatusDecoder:
    """Builds `Status` from the raw slots of a state reply (status or setpoint), fast."""

    def __init__(self, codec: Codec, units: JointUnits):
        slot = codec.slot_of
        self._q = np.array([slot("status", f"position[{j}]") for j in range(JOINTS)])
        self._qd = np.array([slot("status", f"velocity[{j}]") for j in range(JOINTS)])
        self._tau = np.array([slot("status", f"torque[{j}]") for j in range(JOINTS)])
        self._flags = slot("status", "flags")
        self._gripper = slot("status", "gripper_opening")
        self._uptime = slot("status", "uptime")
        self._watchdog_bit = codec.spec.flags["watchdog_hold"]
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
        return Status(
            q=si[0:JOINTS],
            qd=si[JOINTS : 2 * JOINTS],
            torque=si[2 * JOINTS :],
            time_s=time_s,
            gripper_opening=float(raw[self._gripper]),
            flags=flags,
            watchdog_hold=bool(flags >> self._watchdog_bit & 1),
            uptime_s=float(raw[self._uptime]),
        )
