"""The simulator transport: the real firmware core and the arm's plant model, in one process.

`arborist._firmware.Firmware` (the Rust extension) answers 64-byte reports exactly as the board
does, and advances its 1 kHz control loop and the physical plant only when stepped. The lockstep
transport leaves stepping to the driver (simulated time, faster than real); the wall-clock one
steps the firmware by the real time elapsed before every exchange (`--realtime`).

The simulated board's flash (where it keeps its calibration) is saved to a state file named by
its serial number (`arborist.drivers.state`) after every calibration and at close, and loaded
when the same simulated arm (`arm_seed`) is connected again, as a real board keeps it.
"""

from __future__ import annotations

import time
from typing import Any

from arborist.drivers.errors import DeviceDisconnected, DeviceNotFound, DeviceTimeout
from arborist.drivers.state import load_sim_flash, save_sim_flash

CALIBRATION_ID = 35
"""The calibration server's ID (fixed by the protocol): its exchanges may change the flash."""


def load_firmware(
    seed: int = 0,
    robot_yaml: str | None = None,
    *,
    arm_seed: int = 0,
    persist: bool = True,
    options: dict[str, Any] | None = None,
) -> Any:
    """A simulated board: noise and world from `seed`, the physical arm (magnet offsets, serial
    number) from `arm_seed`, the description at `robot_yaml` (or the default), and the flash
    saved for that arm's serial number (unless `persist` is False: a fresh, uncalibrated board).

    options: the simulator's fault and wiring options (e.g. reversed_motor=[1]); a bad one is a
    ValueError naming it.
    """
    try:
        from arborist._firmware import Firmware
    except ImportError as error:
        raise DeviceNotFound(
            f"the firmware simulator extension arborist._firmware is not built ({error}); "
            'run `pip install -e ".[dev]"` (needs a Rust toolchain) or use --device mock'
        ) from None
    kwargs: dict[str, Any] = {"seed": seed, "arm_seed": arm_seed, **(options or {})}
    if robot_yaml is not None:
        kwargs["robot_yaml"] = robot_yaml
    try:
        firmware = Firmware(**kwargs)
        flash = load_sim_flash(firmware.serial) if persist else None
        if flash is not None:
            firmware = Firmware(flash=flash, **kwargs)
    except TypeError as error:  # an unknown option name
        raise ValueError(f"simulator option: {error}") from None
    return firmware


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
    """Exchanges reports with a simulated board; `step(ms)` advances its time.

    persist: save the board's flash to its state file after calibrations and at close.
    """

    def __init__(self, firmware: Any, *, persist: bool = True):
        self.firmware = firmware
        self.persist = persist
        self._closed = False
        self._saved_flash = bytes(firmware.flash()) if persist else b""

    @property
    def serial(self) -> str:
        """The simulated board's USB serial number."""
        return str(self.firmware.serial)

    def exchange(self, report: bytes) -> bytes:
        """One request, one reply, at the firmware's present time."""
        if self._closed:
            raise DeviceDisconnected("the simulated board is closed")
        reply = bytes(self.firmware.exchange(report))
        if not reply:  # a silent board (the simulator's `silent` fault) answers nothing
            raise DeviceTimeout("the simulated board did not answer (it is silent)")
        if report[:4] == CALIBRATION_ID.to_bytes(4, "little"):
            self.save_flash()
        return reply

    def save_flash(self) -> None:
        """Write the board's flash to its state file if it changed (and persisting is on)."""
        if not self.persist:
            return
        flash = bytes(self.firmware.flash())
        if flash != self._saved_flash:
            save_sim_flash(self.serial, flash)
            self._saved_flash = flash

    def step(self, ms: int) -> None:
        """Run the firmware's control loop and the plant for `ms` milliseconds."""
        if ms > 0:
            self.firmware.step(int(ms))

    @property
    def time_s(self) -> float:
        """The firmware's clock, s."""
        return self.firmware.time_ms / 1000.0

    def close(self) -> None:
        """Save the flash and refuse further exchanges."""
        if not self._closed:
            self._closed = True
            self.save_flash()


class WallClockSimTransport(SimTransport):
    """A simulated board paced to the wall clock: each exchange first catches up real time."""

    def __init__(self, firmware: Any, clock: Any = time.monotonic, *, persist: bool = True):
        super().__init__(firmware, persist=persist)
        self._clock = clock
        self._start_s = clock()
        self._start_ms = int(firmware.time_ms)

    def exchange(self, report: bytes) -> bytes:
        """Step the firmware to the wall clock's present, then exchange."""
        target_ms = self._start_ms + int((self._clock() - self._start_s) * 1000.0)
        self.step(target_ms - int(self.firmware.time_ms))
        return super().exchange(report)
