"""The simulator transport: the real firmware core and the arm's plant model, in one process.

`arborist._firmware.Firmware` (the Rust extension) answers 64-byte reports exactly as the board
does, and advances its 1 kHz control loop and the physical plant only when stepped. The lockstep
transport leaves stepping to the driver (simulated time, faster than real); the wall-clock one
steps the firmware by the real time elapsed before every exchange (`--realtime`).
"""

from __future__ import annotations

import time
from typing import Any

from arborist.drivers.errors import DeviceDisconnected, DeviceNotFound


def load_firmware(seed: int = 0, robot_yaml: str | None = None) -> Any:
    """A fresh simulated board for `seed`, with the description at `robot_yaml` (or default)."""
    try:
        from arborist._firmware import Firmware
    except ImportError as error:
        raise DeviceNotFound(
            f"the firmware simulator extension arborist._firmware is not built ({error}); "
            'run `pip install -e ".[dev]"` (needs a Rust toolchain) or use --device mock'
        ) from None
    if robot_yaml is None:
        return Firmware(seed=seed)
    return Firmware(seed=seed, robot_yaml=robot_yaml)


class SimPlant:
    """The simulated world's handle on the arm: payload in the gripper and the true state."""

    def __init__(self, firmware: Any):
        self._firmware = firmware

    def set_payload(self, mass_kg: float) -> None:
        """Put an object of `mass_kg` in the gripper (0 for none); ValueError if negative."""
        if not mass_kg >= 0.0:
            raise ValueError(f"payload mass must be >= 0 kg, got {mass_kg}")
        self._firmware.set_payload(float(mass_kg))

    @property
    def payload_kg(self) -> float:
        """The mass held now, kg."""
        return float(self._firmware.payload_kg)

    def set_gripper_obstruction(self, opening: float) -> None:
        """Block the jaws at `opening` (0..1): an object's width between them; 0 removes it."""
        if not 0.0 <= opening <= 1.0:
            raise ValueError(f"gripper obstruction must be an opening within 0..1, got {opening}")
        self._firmware.set_gripper_obstruction(float(opening))

    def true_state(self) -> dict[str, Any]:
        """The plant's exact state: q_rad, qd_rad_s, time_s, gripper_opening (no sensor noise)."""
        return dict(self._firmware.true_state())


class SimTransport:
    """Exchanges reports with a simulated board; `step(ms)` advances its time."""

    def __init__(self, firmware: Any):
        self.firmware = firmware
        self._closed = False

    def exchange(self, report: bytes) -> bytes:
        """One request, one reply, at the firmware's present time."""
        if self._closed:
            raise DeviceDisconnected("the simulated board is closed")
        return bytes(self.firmware.exchange(report))

    def step(self, ms: int) -> None:
        """Run the firmware's control loop and the plant for `ms` milliseconds."""
        if ms > 0:
            self.firmware.step(int(ms))

    @property
    def time_s(self) -> float:
        """The firmware's clock, s."""
        return self.firmware.time_ms / 1000.0

    def close(self) -> None:
        """Refuse further exchanges."""
        self._closed = True


class WallClockSimTransport(SimTransport):
    """A simulated board paced to the wall clock: each exchange first catches up real time."""

    def __init__(self, firmware: Any, clock: Any = time.monotonic):
        super().__init__(firmware)
        self._clock = clock
        self._start_s = clock()
        self._start_ms = int(firmware.time_ms)

    def exchange(self, report: bytes) -> bytes:
        """Step the firmware to the wall clock's present, then exchange."""
        target_ms = self._start_ms + int((self._clock() - self._start_s) * 1000.0)
        self.step(target_ms - int(self.firmware.time_ms))
        return super().exchange(report)
