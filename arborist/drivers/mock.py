"""`MockRobot`: the Robot API in pure Python, no firmware, for tree-level tests.

Moves are `instant` (the arm is at the setpoint as soon as it is set) or `kinematic` (each joint
runs at its velocity limit toward the setpoint in robot time). Joint torques are the gravity
torques of the kinematics (`Arm.gravity_torques`, with the plant's payload) plus load-cell noise,
so weighing can be tested. Faults are scripted in robot time with `script_fault` and raise the
same exceptions the real driver raises. Like the board, it reports whether it is calibrated
(`calibrated=False` starts it uncalibrated: it then refuses motion until `calibrate`) and its
gripper reading is the last command (unless the description declares an opening sensor).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from arborist.drivers.base import Robot
from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.errors import DeviceDisconnected, DeviceRejected, DeviceTimeout
from arborist.drivers.spec import JOINTS
from arborist.drivers.status import Status
from arborist.drivers.telemetry import TelemetryRecorder
from arborist.robot import RobotDescription

MOTIONS = ("kinematic", "instant")
FAULT_KINDS = ("unplug", "timeout", "stuck_joint", "reject", "watchdog_hold")


@dataclass
class Fault:
    """A scripted fault: from robot time at_s, for duration_s (0: once, or for ever for states)."""

    at_s: float
    kind: str
    joint: int | None = None
    duration_s: float = 0.0
    reason: str = "out_of_limits"
    fired: bool = False

    def active(self, now_s: float) -> bool:
        if now_s < self.at_s:
            return False
        return self.duration_s <= 0 or now_s < self.at_s + self.duration_s


class MockPlant:
    """The mock arm's physical side: the payload in the gripper and the exact state."""

    def __init__(self, robot: MockRobot):
        self._robot = robot
        self.payload_kg = 0.0

    def set_payload(self, mass_kg: float) -> None:
        """Hold an object of `mass_kg` (0 for none); ValueError if negative or not finite."""
        if not (math.isfinite(mass_kg) and mass_kg >= 0.0):
            raise ValueError(f"payload mass must be a finite number >= 0 kg, got {mass_kg}")
        self.payload_kg = float(mass_kg)

    def true_state(self) -> dict[str, Any]:
        """q_rad, qd_rad_s (true, not calibrated), time_s and gripper_opening."""
        r = self._robot
        return {
            "q_rad": r._q_true.copy(),
            "qd_rad_s": r._qd.copy(),
            "time_s": r._t,
            "gripper_opening": r._grip,
        }


class MockRobot(Robot):
    """A pure-Python arm; see the module docstring. Build it with `connect("mock", ...)`."""

    kind = "mock"

    def __init__(
        self,
        description: RobotDescription,
        *,
        seed: int = 0,
        motion: str = "kinematic",
        noise: bool = True,
        realtime: bool = False,
        poll_ms: int = 5,
        calibrated: bool = True,
        telemetry: TelemetryRecorder | None = None,
        codec: Codec = CODEC,
    ):
        if motion not in MOTIONS:
            raise ValueError(f"mock motion must be one of {', '.join(MOTIONS)}, got {motion!r}")
        if poll_ms < 1:
            raise ValueError(f"poll_ms must be >= 1, got {poll_ms}")
        from arborist.kinematics import Arm

        self._t = 0.0
        super().__init__(description, None, telemetry, codec)
        self.plant = MockPlant(self)
        self.motion = motion
        self.noise = noise
        self.realtime = realtime
        self.poll_s = poll_ms / 1000.0
        self.faults: list[Fault] = []
        self._arm = Arm(description)
        self._rng = np.random.default_rng(seed)
        self._q_true = np.array(description.home_rad, dtype=float)
        self._magnet_ticks = np.zeros(JOINTS)
        if not calibrated:
            # Like a fresh arm (and the simulator): powered up in the calibration pose (DH zero)
            # with its magnets at random angles, so it reads raw ticks until calibrated.
            self._q_true = np.zeros(JOINTS)
            ticks = description.encoder_ticks_per_rev
            self._magnet_ticks = np.floor(self._rng.uniform(0, ticks, JOINTS))
        self._target = self._q_true.copy()
        self._qd = np.zeros(JOINTS)
        self._home_offset_ticks = np.zeros(JOINTS)
        self._offset = self._reading_offset()
        self._grip = 1.0
        self._grip_target = 1.0
        self._sensor = description.gripper.feedback == "opening_sensor"
        self._calibrated = bool(calibrated)
        self._stored = bool(calibrated)
        self._enabled = False
        self._latest: Status | None = None
        self._held = False
        self._unplugged_at: float | None = None
        self._vmax = description.max_velocity_rad_s
        self._flags = codec.spec.flags

    # ------------------------------------------------------------------ faults
    def script_fault(
        self,
        at_s: float,
        kind: str,
        *,
        joint: int | None = None,
        duration_s: float = 0.0,
        reason: str = "out_of_limits",
    ) -> Fault:
        """Schedule a fault at robot time `at_s`.

        unplug: every later call raises DeviceDisconnected. timeout: calls raise DeviceTimeout for
        `duration_s` (0: the next call only). stuck_joint: `joint` stops moving (for duration_s,
        0: for ever). reject: the next command raises DeviceRejected(`reason`). watchdog_hold: the
        arm holds its pose and reports watchdog_hold until the next move_joints.
        """
        if kind not in FAULT_KINDS:
            raise ValueError(
                f"unknown fault kind {kind!r}; expected one of {', '.join(FAULT_KINDS)}"
            )
        if not math.isfinite(at_s) or at_s < 0:
            raise ValueError(f"fault time at_s must be a finite number >= 0, got {at_s}")
        if kind == "stuck_joint" and joint not in range(JOINTS):
            raise ValueError(f"stuck_joint needs joint= 0..{JOINTS - 1}, got {joint!r}")
        if kind == "reject" and reason not in self.codec.spec.reasons:
            raise ValueError(
                f"unknown reject reason {reason!r}; "
                f"expected one of {', '.join(self.codec.spec.reasons)}"
            )
        fault = Fault(float(at_s), kind, joint, float(duration_s), reason)
        self.faults.append(fault)
        return fault

    def _gate(self, command: str | None = None) -> None:
        """Raise the exception a due fault causes for this call (command: its server name)."""
        now = self._t
        if self._unplugged_at is not None:
            raise DeviceDisconnected(f"mock device unplugged at t={self._unplugged_at:.3f} s")
        for fault in self.faults:
            if (fault.fired and fault.duration_s <= 0) or not fault.active(now):
                continue
            if fault.kind == "unplug":
                fault.fired = True
                self._unplugged_at = fault.at_s
                raise DeviceDisconnected(f"mock device unplugged at t={fault.at_s:.3f} s")
            if fault.kind == "timeout":
                fault.fired = True
                raise DeviceTimeout(f"mock device: no reply (scripted timeout at t={now:.3f} s)")
            if fault.kind == "watchdog_hold" and not fault.fired:
                fault.fired = True
                self._held = True
            if fault.kind == "reject" and command is not None:
                fault.fired = True
                code = self.codec.spec.reasons[fault.reason][0]
                raise DeviceRejected(
                    command, self.codec.ids[command], fault.reason, code, -1, None, "scripted"
                )

    def _stuck(self) -> np.ndarray:
        stuck = np.zeros(JOINTS, dtype=bool)
        for fault in self.faults:
            if fault.kind == "stuck_joint" and fault.active(self._t):
                stuck[fault.joint] = True
        return stuck

    # ------------------------------------------------------------------ physics
    def _advance(self, dt: float) -> None:
        if dt <= 0:
            return
        moving = ~self._stuck()
        if self._held:
            moving[:] = False
        error = self._target - self._q_true
        step = np.clip(error, -self._vmax * dt, self._vmax * dt) * moving
        self._q_true = self._q_true + step
        self._qd = step / dt
        travel = dt / self.description.gripper.travel_time_s
        self._grip += float(np.clip(self._grip_target - self._grip, -travel, travel))
        self._t += dt

    def _sample(self) -> Status:
        payload = self.plant.payload_kg
        torque = self._arm.gravity_torques(self._q_true, payload).reshape(JOINTS)
        if self.noise:
            sigma_counts = np.array([j.load_cell.noise_counts for j in self.description.joints])
            sigma = sigma_counts * self.units.scale_nm_per_count
            torque = torque + self._rng.normal(0.0, 1.0, JOINTS) * sigma / math.sqrt(
                self.settings["load_cell_samples"]
            )
        flags = 0
        if self._held:
            flags |= 1 << self._flags["watchdog_hold"]
        if self.settings["gravity_compensation"]:
            flags |= 1 << self._flags["gravity_compensation"]
        if self._calibrated:
            flags |= 1 << self._flags["calibrated"]
        if self._enabled:
            flags |= 1 << self._flags["enabled"]
        status = Status(
            q=self._q_true - self._offset,
            qd=self._qd.copy(),
            torque=torque,
            time_s=self._t,
            gripper_opening=self._grip if self._sensor else self._grip_target,
            flags=flags,
            watchdog_hold=self._held,
            uptime_s=self._t,
            calibrated=self._calibrated,
            enabled=self._enabled,
            gripper_command=self._grip_target,
        )
        self._latest = status
        if self.telemetry is not None:
            self.telemetry.record(self.setpoint_rad, status)
        return status

    # ------------------------------------------------------------------ the API
    def status(self) -> Status:
        """The state at the present robot time."""
        self._ensure_open()
        self._gate()
        return self._sample()

    def now(self) -> float:
        """Mock robot time, s."""
        return self._t

    def sleep(self, seconds: float) -> None:
        """Advance robot time by `seconds`, moving the arm and firing due faults on the way."""
        if not seconds >= 0:
            raise ValueError(f"sleep: seconds must be >= 0, got {seconds}")
        self._ensure_open()
        end = self._t + seconds
        started = time.monotonic()
        while self._t < end - 1e-12:
            next_fault = min((f.at_s for f in self.faults if self._t < f.at_s < end), default=end)
            dt = min(self.poll_s, end - self._t, next_fault - self._t)
            self._advance(dt)
            self._gate()
            self._sample()
            if self.realtime:
                lag = (self._t - (end - seconds)) - (time.monotonic() - started)
                if lag > 0:
                    time.sleep(lag)

    def _latest_status(self) -> Status | None:
        return self._latest

    def _serial(self) -> str:
        return "MOCK"

    def _reading_offset(self) -> np.ndarray:
        """reading = true angle - this (rad): the raw ticks (true angle + magnet) less the home
        offset, wrapped to half a turn either way."""
        ticks = self.description.encoder_ticks_per_rev
        wrapped = (
            np.mod(self._home_offset_ticks - self._magnet_ticks + ticks / 2, ticks) - ticks / 2
        )
        return self.units.ticks_to_rad(wrapped)

    def _refuse_uncalibrated(self) -> None:
        if not self._calibrated:
            code = self.codec.spec.reasons["not_calibrated"][0]
            slot = self.codec.request_field("setpoint", "enable").slot
            raise DeviceRejected(
                "setpoint", self.codec.ids["setpoint"], "not_calibrated", code, slot, "enable"
            )

    def _send_setpoint(self, q: np.ndarray, qd: np.ndarray) -> None:
        self._gate("setpoint")
        self._refuse_uncalibrated()
        self._held = False
        self._enabled = True
        self._target = q + self._offset
        if self.motion == "instant":
            self._q_true = np.where(self._stuck(), self._q_true, self._target)
            self._qd = np.zeros(JOINTS)

    def _hold(self, q: np.ndarray, enable: bool = True) -> None:
        self._gate("setpoint")
        if enable:
            self._refuse_uncalibrated()
        self._held = False
        self._enabled = enable
        self._target = q + self._offset if enable else self._q_true.copy()

    def _send_config(self, fields: dict[str, float]) -> None:
        self._gate("pid_config")

    def _calibration_request(
        self, mode: str, positions: np.ndarray, store: bool
    ) -> tuple[np.ndarray, bool]:
        self._gate("calibration")
        fields = {f"position[{j}]": float(positions[j]) for j in range(JOINTS)}
        self.codec.encode_request("calibration", {**fields, "mode": mode, "store": int(store)})
        # Raw encoder ticks at which each joint reads zero, in 0..ticks_per_rev as the firmware
        # keeps them.
        ticks_per_rev = self.description.encoder_ticks_per_rev
        if mode == "relative":
            offsets = self._home_offset_ticks + positions
        elif mode == "absolute":
            offsets = np.asarray(positions, dtype=float)
        else:
            offsets = np.zeros(JOINTS)
        self._home_offset_ticks = np.mod(offsets, ticks_per_rev)
        self._offset = self._reading_offset()
        self._calibrated = mode != "clear"
        self._stored = store or (self._stored and mode == "relative" and not positions.any())
        self._enabled = False
        self._target = self._q_true.copy()
        return self._home_offset_ticks.copy(), self._stored

    def _gripper(self, command: str) -> None:
        self._gate("gripper")
        self._grip_target = 1.0 if command == "open" else 0.0
        if self.motion == "instant":
            self._grip = self._grip_target

    def _close(self) -> None:
        pass
