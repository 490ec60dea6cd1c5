"""`Robot`: the one API every device level offers (sim, mock, hid), and what they share.

Host-side checks live here so every level refuses the same bad input the same way, before
anything is sent: joint limits from the robot description (JointLimitError naming the joint, the
value and the limit), the velocity feed-forward bound (FeedForwardError), gain and option ranges
from the protocol spec (FieldError), and motion on an arm that is not calibrated (NotCalibrated:
the board would refuse to enable its drives).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque
from typing import Any, NamedTuple, Protocol

import numpy as np

from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.errors import (
    DeviceDisconnected,
    DeviceError,
    FeedForwardError,
    JointLimitError,
    NotCalibrated,
)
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


FEEDFORWARD_TTL_MS = 100
"""How long a setpoint's velocity feed-forward acts (ms): one planner step at 100 Hz with margin;
a host that stops streaming leaves no feed-forward behind after this."""

_ZEROS = np.zeros(JOINTS)
_ZEROS.setflags(write=False)


def _floats(values: np.ndarray) -> tuple[float, ...]:
    return tuple(np.asarray(values, dtype=float).tolist())


def polarity_mask(description: RobotDescription) -> int:
    """The pid_config polarity_mask of a description: bit j a reversed motor, bit 3+j a reversed
    encoder (motor_polarity / encoder_polarity -1 on joint j)."""
    mask = 0
    for j, joint in enumerate(description.joints):
        if joint.motor_polarity < 0:
            mask |= 1 << j
        if joint.encoder_polarity < 0:
            mask |= 1 << (JOINTS + j)
    return mask


def check_home_offsets(offsets: np.ndarray, description: RobotDescription) -> np.ndarray:
    """Absolute home offsets must be raw encoder readings, 0 <= ticks < ticks_per_rev (the
    calibration server's absolute mode); ValueError naming the joint otherwise."""
    ticks = description.encoder_ticks_per_rev
    for j, value in enumerate(offsets):
        if not (math.isfinite(value) and 0 <= value < ticks):
            raise ValueError(
                f"home_offset_ticks[{j}] ({description.joints[j].name}): {value} is not a raw "
                f"encoder reading 0 <= ticks < {ticks}; nothing was sent"
            )
    return offsets


def feedforward_limit_rad_s(description: RobotDescription, codec: Codec) -> np.ndarray:
    """Per joint, the largest velocity feed-forward the host sends (rad/s): the joint's
    max_velocity_rad_s, within the spec's bound on the setpoint's velocity slots."""
    limits = []
    for j, joint in enumerate(description.joints):
        field = codec.request_field("setpoint", f"velocity[{j}]")
        ends = [abs(v) for v in (field.minimum, field.maximum) if v is not None]
        bound = min(ends, default=math.inf) * description.rad_per_tick
        limits.append(min(joint.max_velocity_rad_s, bound))
    return np.array(limits)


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
        self._qd_limit = feedforward_limit_rad_s(description, codec)
        # The same bounds as Python floats: checking 3 numbers in Python beats numpy's per-call
        # overhead on the setpoint path (the drivers' benchmark, bench/bench_drivers.py).
        self._bounds = tuple(zip(self._lower.tolist(), self._upper.tolist(), strict=True))
        self._qd_bounds = tuple((self._qd_limit * (1.0 + 1e-6)).tolist())
        fw = description.firmware
        self.settings: dict[str, float] = {
            "gravity_compensation": int(fw.gravity_compensation),
            "load_cell_samples": fw.load_cell_samples,
            "watchdog_ms": fw.watchdog_ms,
            "feedforward_ttl_ms": FEEDFORWARD_TTL_MS,
            "payload_kg": 0.0,
            "polarity_mask": polarity_mask(description),
        }
        self._closed = False

    # ------------------------------------------------------------------ the API
    @abstractmethod
    def status(self) -> Status:
        """The latest joint state (q rad, qd rad/s, torque N·m, gripper, flags)."""

    @property
    def serial(self) -> str:
        """The board's USB serial number (the simulated board's, on sim; 'MOCK' on mock)."""
        return self._serial()

    def move_joints(self, q: Any, qd: Any = None) -> None:
        """Set the joint setpoints (rad; optional velocity feed-forward qd, rad/s) with the
        drives enabled; returns at once.

        Raises, sending nothing: JointLimitError if a joint lies outside its limits,
        FeedForwardError if a feed-forward is beyond the joint's speed bound, NotCalibrated if the
        latest status says the arm is not calibrated (the board would refuse to enable it).
        """
        target = self.check_joints(q)
        velocity = _ZEROS if qd is None else self.check_feedforward(qd)
        self._ensure_open()
        self._check_calibrated()
        self._log("move_joints", q=_floats(target), qd=_floats(velocity))
        previous, self.setpoint_rad = self.setpoint_rad, target
        try:
            self._send_setpoint(target, velocity)
        except BaseException:
            self.setpoint_rad = previous
            raise

    def set_gains(self, kp: Any, ki: Any, kd: Any) -> None:
        """Set the PID gains of every joint (numbers or 3 each), acting on joint angle and giving
        a servo command in [-1, 1]: kp 1/rad, ki 1/(rad·s), kd s/rad."""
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
        # Whole-number options stay ints; the payload (kg) is a real number.
        self.settings = {k: v if k == "payload_kg" else int(v) for k, v in settings.items()}

    def set_payload(self, mass_kg: float) -> None:
        """Tell the firmware the mass held at the tool (kg, 0..1.5), so its gravity feed-forward
        holds it; FieldError outside the spec's range, sending nothing."""
        settings = dict(self.settings)
        settings["payload_kg"] = float(mass_kg)
        fields = self._pid_fields(self.kp, self.ki, self.kd, settings)
        self._ensure_open()
        self._log("set_payload", mass_kg=float(mass_kg))
        self._send_config(fields)
        self.settings = settings

    def calibrate(
        self, reads_rad: Any = None, *, store: bool = False, measured_rad: Any = None
    ) -> np.ndarray:
        """Re-home the encoders so the present pose reads `reads_rad` (default zero, as the seed's
        calibration server does; the calibration pose is DH zero); `store` also writes the home
        offsets to the board's flash. `measured_rad` is the present reading as the caller
        averaged it (default: the latest status). The drives stay at stop (every calibration
        leaves them so) until the next move enables them. Returns the new home offsets, ticks.
        """
        target = np.zeros(JOINTS) if reads_rad is None else self.check_joints(reads_rad)
        here = self.status().q if measured_rad is None else joint_vector(measured_rad, "measured")
        self._ensure_open()
        self._log("calibrate", reads_rad=_floats(target), store=bool(store))
        shift = self.units.rad_to_ticks(np.asarray(here) - target)
        offsets, _ = self._calibration_request("relative", shift, bool(store))
        self.setpoint_rad = None  # the drives stay at stop until the next move enables them
        return offsets

    def read_calibration(self, *, store: bool = False) -> tuple[np.ndarray, bool]:
        """The home offsets in force (ticks) and whether flash holds them; `store` writes them to
        flash first. Sends a relative calibration of zero ticks, which changes no offset (but,
        like every calibration, puts the drives at stop until the next move)."""
        self._ensure_open()
        self._log("read_calibration", store=bool(store))
        return self._calibration_request("relative", np.zeros(JOINTS), bool(store))

    def restore_calibration(self, home_offset_ticks: Any, *, store: bool = False) -> np.ndarray:
        """Set the home offsets directly (raw encoder ticks at which each joint reads zero, as
        `calibrate` returned them), e.g. from a robot description; the drives stay at stop until
        the next move. Returns the offsets now in force."""
        offsets = check_home_offsets(
            joint_vector(home_offset_ticks, "home_offset_ticks"), self.description
        )
        self._ensure_open()
        self._log("restore_calibration", home_offset_ticks=_floats(offsets), store=bool(store))
        return self._calibration_request("absolute", offsets, bool(store))[0]

    def clear_calibration(self, *, store: bool = False) -> None:
        """Forget the home offsets (the arm reads uncalibrated, drives at stop); `store` also
        erases them from flash."""
        self._ensure_open()
        self._log("clear_calibration", store=bool(store))
        self._calibration_request("clear", np.zeros(JOINTS), bool(store))
        self.setpoint_rad = None

    def disable(self) -> None:
        """Put every drive at stop (servo outputs 1.5 ms) until the next move; never raises a
        DeviceError (like stop, for error paths)."""
        if self._closed:
            return
        try:
            q = np.clip(self.status().q, self._lower, self._upper)
            self._log("disable", q=_floats(q))
            self._hold(q, enable=False)
        except DeviceError as error:
            self.last_error = error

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
                status = self.status()
                q = np.clip(status.q, self._lower, self._upper)
                self._log("stop", q=_floats(q))
                # An uncalibrated arm cannot be enabled: its drives are put (and kept) at stop.
                self._hold(q, enable=status.calibrated)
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
        values = target.tolist()
        if all(lo <= v <= hi for v, (lo, hi) in zip(values, self._bounds, strict=True)):
            return target  # NaN fails every comparison, so it is caught below
        for i, joint in enumerate(self.description.joints):
            value = float(target[i])
            if not (math.isfinite(value) and joint.lower_rad <= value <= joint.upper_rad):
                raise JointLimitError(joint.name, i, value, joint.lower_rad, joint.upper_rad)
        return target

    def check_feedforward(self, qd: Any) -> np.ndarray:
        """qd as an array of 3 rad/s within each joint's feed-forward bound, or FeedForwardError
        naming the joint, the value and the bound (nothing is sent)."""
        velocity = joint_vector(qd, "qd")
        # A planner at the speed limit lands on it give or take rounding: that is within bound.
        bounds = zip(velocity.tolist(), self._qd_bounds, strict=True)
        outside = [not abs(value) <= bound for value, bound in bounds]  # NaN is outside
        if not any(outside):
            return np.clip(velocity, -self._qd_limit, self._qd_limit)
        j = outside.index(True)
        raise FeedForwardError(
            self.description.joints[j].name, j, float(velocity[j]), float(self._qd_limit[j])
        )

    def _check_calibrated(self) -> None:
        status = self._latest_status()
        if status is not None and not status.calibrated:
            raise NotCalibrated(
                f"{self!r}: the arm is not calibrated, so the board keeps its drives at stop; "
                "run `arborist calibrate arm` (or the mission node `calibrate`) first"
            )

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
    def _hold(self, q: np.ndarray, enable: bool = True) -> None: ...

    @abstractmethod
    def _send_config(self, fields: dict[str, float]) -> None: ...

    @abstractmethod
    def _calibration_request(
        self, mode: str, positions: np.ndarray, store: bool
    ) -> tuple[np.ndarray, bool]:
        """One calibration request (mode relative/absolute/clear): the home offsets in force
        (ticks) and whether flash holds them."""

    @abstractmethod
    def _latest_status(self) -> Status | None:
        """The newest status without a new exchange (None before the first)."""

    @abstractmethod
    def _serial(self) -> str: ...

    @abstractmethod
    def _gripper(self, command: str) -> None: ...

    @abstractmethod
    def _close(self) -> None: ...
