"""`Robot`: the one API every device level offers (sim, mock, hid), and what they share.

Host-side checks live here so every level refuses the same bad input the same way, before
anything is sent: joint limits from the robot description (JointLimitError naming the joint, the
value and the limit), and gain and option ranges from the protocol spec (FieldError).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from typing import Any, NamedTuple, Protocol

import numpy as np

from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.errors import DeviceDisconnected, DeviceError, JointLimitError
from arborist.drivers.spec import JOINTS
from arborist.drivers.status import Status
from arborist.drivers.telemetry import TelemetryRecorder
from arborist.robot import RobotDescription
from arborist.units import JointUnits


class Command(NamedTuple):
    """One host command as recorded: robot time (s), the method name and its arguments (SI)."""

    time_s: float
    name: str
    args: dict[str, Any]


class Plant(Protocol):
    """The simulated arm's physical side, for the simulated world (None on real hardware)."""

    def set_payload(self, mass_kg: float) -> None: ...

    def true_state(self) -> dict[str, Any]: ...


def joint_vector(value: Any, name: str) -> np.ndarray:
    """A scalar or 3 numbers as a float array of 3; ValueError naming `name` otherwise."""
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = np.full(JOINTS, float(array))
    if array.shape != (JOINTS,):
        raise ValueError(f"{name}: expected a number or {JOINTS} numbers, got shape {array.shape}")
    return array


_ZEROS = np.zeros(JOINTS)
_ZEROS.setflags(write=False)


def _floats(values: np.ndarray) -> tuple[float, ...]:
    return tuple(np.asarray(values, dtype=float).tolist())


class Robot(ABC):
    """A connected arm. Use `arborist.drivers.connect`; close it, or use it as a context manager.

    All waiting happens in the robot's clock (`now`, `sleep`): simulated on sim and mock, the wall
    clock on hid. Every command is appended to `commands` (a deque of `Command`; on sim and hid
    it keeps the newest `max_commands`, 10 000 by default, so streaming setpoints cannot grow it
    without bound; the mock keeps them all).
    """

    kind: str

    def __init__(
        self,
        description: RobotDescription,
        plant: Plant | None,
        telemetry: TelemetryRecorder | None,
        codec: Codec = CODEC,
        max_commands: int | None = None,
    ):
        self.description = description
        self.plant = plant
        self.telemetry = telemetry
        self.codec = codec
        self.units = JointUnits.from_robot(description)
        self.commands: deque[Command] = deque(maxlen=max_commands)
        self._lower = description.lower_rad
        self._upper = description.upper_rad
        self.setpoint_rad: np.ndarray | None = None
        self.last_error: BaseException | None = None
        self.kp = np.array([j.gains.kp for j in description.joints])
        self.ki = np.array([j.gains.ki for j in description.joints])
        self.kd = np.array([j.gains.kd for j in description.joints])
        fw = description.firmware
        self.settings: dict[str, int] = {
            "gravity_compensation": int(fw.gravity_compensation),
            "load_cell_samples": fw.load_cell_samples,
            "watchdog_ms": fw.watchdog_ms,
        }
        self._closed = False

    # ------------------------------------------------------------------ the API
    @abstractmethod
    def status(self) -> Status:
        """The latest joint state (q rad, qd rad/s, torque N·m, gripper, flags)."""

    def move_joints(self, q: Any, qd: Any = None) -> None:
        """Set the joint setpoints (rad; optional velocity feed-forward qd, rad/s); returns at once.

        Raises JointLimitError, sending nothing, if any joint lies outside its limits.
        """
        target = self.check_joints(q)
        velocity = _ZEROS if qd is None else joint_vector(qd, "qd")
        if qd is not None and not np.isfinite(velocity).all():
            raise ValueError(f"qd: velocity feed-forward must be finite, got {velocity}")
        self._ensure_open()
        self._log("move_joints", q=_floats(target), qd=_floats(velocity))
        previous, self.setpoint_rad = self.setpoint_rad, target
        try:
            self._send_setpoint(target, velocity)
        except BaseException:
            self.setpoint_rad = previous
            raise

    def set_gains(self, kp: Any, ki: Any, kd: Any) -> None:
        """Set the PID gains of every joint (numbers or 3 each; N·m/rad, N·m/(rad·s), N·m·s/rad)."""
        gains = (joint_vector(kp, "kp"), joint_vector(ki, "ki"), joint_vector(kd, "kd"))
        fields = self._pid_fields(*gains, self.settings)
        self._ensure_open()
        self._log("set_gains", kp=_floats(gains[0]), ki=_floats(gains[1]), kd=_floats(gains[2]))
        self._send_config(fields)
        self.kp, self.ki, self.kd = gains

    def configure(
        self,
        gravity_compensation: bool | None = None,
        load_cell_samples: int | None = None,
        watchdog_ms: int | None = None,
    ) -> None:
        """Change firmware options (None keeps one): gravity feed-forward, load-cell samples
        averaged per status, and the host silence (ms) after which the arm is held."""
        settings = dict(self.settings)
        given = {
            "gravity_compensation": gravity_compensation,
            "load_cell_samples": load_cell_samples,
            "watchdog_ms": watchdog_ms,
        }
        for key, value in given.items():
            if value is not None:
                settings[key] = value
        fields = self._pid_fields(self.kp, self.ki, self.kd, settings)
        self._ensure_open()
        self._log("configure", **{k: v for k, v in given.items() if v is not None})
        self._send_config(fields)
        self.settings = {k: int(v) for k, v in settings.items()}

    def calibrate(self, reads_rad: Any = None) -> np.ndarray:
        """Re-home the encoders so the present pose reads `reads_rad` (default zero, as the seed's
        calibration server does); then hold that pose. Returns the new home offsets, ticks."""
        target = np.zeros(JOINTS) if reads_rad is None else self.check_joints(reads_rad)
        self._ensure_open()
        self._log("calibrate", reads_rad=_floats(target))
        offsets = self._calibrate(target)
        self.setpoint_rad = target
        return offsets

    def open_gripper(self) -> None:
        """Start opening the gripper; returns at once (status().gripper_opening shows progress)."""
        self._ensure_open()
        self._log("open_gripper")
        self._gripper("open")

    def close_gripper(self) -> None:
        """Start closing the gripper; returns at once."""
        self._ensure_open()
        self._log("close_gripper")
        self._gripper("close")

    @abstractmethod
    def now(self) -> float:
        """The robot's clock, s."""

    @abstractmethod
    def sleep(self, seconds: float) -> None:
        """Wait `seconds` in the robot's clock (simulated time advances on sim and mock)."""

    def stop(self) -> bool:
        """Hold the present pose (setpoint = measured q, clipped to the limits).

        For Ctrl-C and error paths: never raises a DeviceError; returns False (and keeps the error
        in `last_error`) when the device could not be reached.
        """
        if self._closed:
            return False
        for _ in range(2):  # a second try outlives one transient fault (a single timeout)
            try:
                q = np.clip(self.status().q, self._lower, self._upper)
                self._log("stop", q=_floats(q))
                self._hold(q)
                self.setpoint_rad = q
                return True
            except DeviceError as error:
                self.last_error = error
        return False

    def close(self) -> None:
        """Release the device and flush telemetry (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._close()
        finally:
            if self.telemetry is not None:
                self.telemetry.close()

    def __enter__(self) -> Robot:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.stop()
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else "open"
        return f"<{type(self).__name__} kind={self.kind} robot={self.description.name} {state}>"

    # ------------------------------------------------------------------ shared checks
    def check_joints(self, q: Any) -> np.ndarray:
        """q as an array of 3 rad inside the description's limits, or JointLimitError."""
        target = joint_vector(q, "q")
        if (target >= self._lower).all() and (target <= self._upper).all():
            return target  # NaN fails both comparisons, so it is caught below
        for i, joint in enumerate(self.description.joints):
            value = float(target[i])
            if not (math.isfinite(value) and joint.lower_rad <= value <= joint.upper_rad):
                raise JointLimitError(joint.name, i, value, joint.lower_rad, joint.upper_rad)
        return target

    def _pid_fields(self, kp, ki, kd, settings: dict[str, Any]) -> dict[str, float]:
        fields: dict[str, float] = {}
        for j in range(JOINTS):
            fields[f"kp[{j}]"] = float(kp[j])
            fields[f"ki[{j}]"] = float(ki[j])
            fields[f"kd[{j}]"] = float(kd[j])
        for key, value in settings.items():
            fields[key] = float(value)
        self.codec.encode_request("pid_config", fields)  # validates against the spec's ranges
        return fields

    def _log(self, name: str, **args: Any) -> None:
        self.commands.append(Command(self.now(), name, args))

    def _ensure_open(self) -> None:
        if self._closed:
            raise DeviceDisconnected(f"{self!r}: the robot is closed")

    # ------------------------------------------------------------------ per level
    @abstractmethod
    def _send_setpoint(self, q: np.ndarray, qd: np.ndarray) -> None: ...

    @abstractmethod
    def _hold(self, q: np.ndarray) -> None: ...

    @abstractmethod
    def _send_config(self, fields: dict[str, float]) -> None: ...

    @abstractmethod
    def _calibrate(self, reads_rad: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def _gripper(self, command: str) -> None: ...

    @abstractmethod
    def _close(self) -> None: ...
