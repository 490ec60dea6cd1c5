"""Device faults a test scripts in robot time: a lost device, a timeout, a stuck joint, ...

On the mock device these are the mock's own scripted faults (`MockRobot.script_fault`). On the
sim device the firmware runs for real, so the wire-level faults (a lost device, a timeout) are
injected between the driver and the simulator by `FaultyTransport`; joint-level faults need the
mock. Times are robot time since the run started, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from arborist.drivers import DeviceDisconnected, DeviceTimeout

__all__ = ["DeviceFaults", "FaultyTransport", "ScheduledFault", "UnsupportedFaultError"]

SIM_KINDS = ("unplug", "timeout")


class UnsupportedFaultError(ValueError):
    """The scripted fault does not exist on this device (most need the mock)."""


@dataclass
class ScheduledFault:
    """A wire fault on the sim: from absolute robot time at_s, for duration_s (0: one exchange)."""

    at_s: float
    kind: str
    duration_s: float = 0.0
    fired: bool = False


class FaultyTransport:
    """Wraps the simulator's transport and fails exchanges as scheduled (lost device, timeout)."""

    def __init__(self, inner: Any):
        self.inner = inner
        self.faults: list[ScheduledFault] = []
        self.unplugged_at_s: float | None = None

    @property
    def time_s(self) -> float:
        return self.inner.time_s

    def _gate(self) -> None:
        now = self.inner.time_s
        if self.unplugged_at_s is not None:
            raise DeviceDisconnected(f"sim device unplugged at t={self.unplugged_at_s:.3f} s")
        for fault in self.faults:
            if now < fault.at_s:
                continue
            if fault.kind == "unplug":
                self.unplugged_at_s = fault.at_s
                raise DeviceDisconnected(f"sim device unplugged at t={fault.at_s:.3f} s")
            once_done = fault.duration_s <= 0 and fault.fired
            if once_done or (fault.duration_s > 0 and now >= fault.at_s + fault.duration_s):
                continue
            fault.fired = True
            raise DeviceTimeout(f"sim device: no reply (scripted timeout at t={now:.3f} s)")

    def exchange(self, report: bytes) -> bytes:
        self._gate()
        return self.inner.exchange(report)

    def step(self, ms: int) -> None:
        self.inner.step(ms)  # the board keeps running (and its watchdog holds the arm)

    def close(self) -> None:
        self.inner.close()


def _check_time(name: str, value: float) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: expected a finite time >= 0 s, got {value!r}")


class DeviceFaults:
    """Scripts device faults for one harness's robot; times are s since the run started."""

    def __init__(self, robot: Any, start_s: float):
        self.robot = robot
        self.start_s = start_s
        self._transport: FaultyTransport | None = None
        if robot.kind == "sim":
            link = robot.link
            if not isinstance(link.transport, FaultyTransport):
                link.transport = FaultyTransport(link.transport)
            self._transport = link.transport

    def _absolute(self, at_s: float | None) -> float:
        if at_s is None:
            return float(self.robot.now())
        _check_time("at_s", at_s)
        return self.start_s + float(at_s)

    def _mock(self, kind: str, at_s: float | None, **options: Any) -> Any:
        if self.robot.kind != "mock":
            raise UnsupportedFaultError(
                f"fault '{kind}' needs the mock device (this harness runs on "
                f"'{self.robot.kind}'); on the sim only lose_device and device_timeout exist"
            )
        return self.robot.script_fault(self._absolute(at_s), kind, **options)

    def _wire(self, kind: str, at_s: float | None, duration_s: float) -> Any:
        _check_time("duration_s", duration_s)
        if self._transport is None:
            return self._mock(kind, at_s, duration_s=duration_s)
        fault = ScheduledFault(self._absolute(at_s), kind, float(duration_s))
        self._transport.faults.append(fault)
        return fault

    def lose_device(self, at_s: float | None = None) -> Any:
        """The device disappears (USB unplugged) at at_s (default: now); every later call fails."""
        return self._wire("unplug", at_s, 0.0)

    def device_timeout(self, at_s: float | None = None, duration_s: float = 0.0) -> Any:
        """Calls get no reply (DeviceTimeout) from at_s for duration_s (0: the next call only)."""
        return self._wire("timeout", at_s, duration_s)

    def stuck_joint(self, joint: int, at_s: float | None = None, duration_s: float = 0.0) -> Any:
        """Joint `joint` (0..2) stops moving from at_s for duration_s (0: for ever). Mock only."""
        _check_time("duration_s", duration_s)
        return self._mock("stuck_joint", at_s, joint=joint, duration_s=duration_s)

    def reject_next_command(self, at_s: float | None = None, reason: str = "out_of_limits") -> Any:
        """The next command after at_s is refused (DeviceRejected with `reason`). Mock only."""
        return self._mock("reject", at_s, reason=reason)

    def watchdog_hold(self, at_s: float | None = None) -> Any:
        """The arm holds its pose (firmware watchdog) until the next move_joints. Mock only."""
        return self._mock("watchdog_hold", at_s)
