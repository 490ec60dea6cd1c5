"""`DeviceRobot`: the Robot API over the wire protocol (the real board or the firmware simulator).

Every request is encoded by the codec and every reply decoded and checked: a reply must answer the
server asked, an error reply raises DeviceRejected, and a configuration reply must echo what was
sent. State replies (status and setpoint) become the latest `Status` and a telemetry row.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from arborist.drivers.base import Plant, Robot
from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.errors import DeviceTimeout, MalformedReport
from arborist.drivers.spec import JOINTS
from arborist.drivers.status import Status, StatusDecoder
from arborist.drivers.telemetry import TelemetryRecorder
from arborist.robot import RobotDescription

STATE_SERVERS = ("status", "setpoint")
FLASH_WRITE_S = 0.6
"""The longest a calibration with store = 1 stalls the board (the spec says up to 0.5 s), s."""


class DeviceRobot(Robot):
    """A Robot whose commands are protocol exchanges over a link (see arborist.drivers.link).

    Built by `connect`; `make_link(poll_report, on_state)` creates the link once the robot can
    receive state. On connect it waits for the first status and sends the description's gains,
    firmware options and joint polarity, so the device's configuration is known. `serial` is the
    board's USB serial number.
    """

    def __init__(
        self,
        kind: str,
        description: RobotDescription,
        make_link: Any,
        *,
        plant: Plant | None = None,
        telemetry: TelemetryRecorder | None = None,
        codec: Codec = CODEC,
        configure_on_connect: bool = True,
        max_commands: int | None = 10_000,
        serial: str = "",
    ):
        super().__init__(description, plant, telemetry, codec, max_commands)
        self.kind = kind
        self._decoder = StatusDecoder(codec, self.units)
        self._state_ids = {codec.ids[name] for name in STATE_SERVERS}
        self._latest: Status | None = None
        self._latest_lock = threading.Lock()
        self._poll = codec.encode_request("status")
        names = [f"position[{j}]" for j in range(JOINTS)] + [
            f"velocity[{j}]" for j in range(JOINTS)
        ]
        self._pack_setpoint = codec.packer("setpoint", [*names, "enable"])
        self._serial_number = serial
        self.link = make_link(self._poll, self._on_state)
        try:
            if hasattr(self.link, "wait_first_state"):
                self.link.wait_first_state()
            else:
                self.link.poll()
            if configure_on_connect:
                self._send_config(self._pid_fields(self.kp, self.ki, self.kd, self.settings))
        except BaseException:
            self.link.close()
            raise

    # ------------------------------------------------------------------ state
    def _on_state(self, time_s: float, reply: bytes) -> None:
        """Decode a state reply (runs in the poller thread on a threaded link)."""
        server_id, values = self.codec.unpack_array(reply)
        if server_id not in self._state_ids:
            # An error reply raises DeviceRejected; anything else is MalformedReport.
            self.codec.decode_reply(reply, expect="status")
            raise MalformedReport(f"expected a state reply, got server ID {server_id}")
        if not np.isfinite(values).all():
            raise MalformedReport(f"state reply with non-finite values: {values.tolist()}")
        status = self._decoder.decode(values, time_s)
        with self._latest_lock:
            self._latest = status
        if self.telemetry is not None:
            self.telemetry.record(self.setpoint_rad, status)

    def go_silent(self, seconds: float) -> None:
        """Send nothing for `seconds` (robot time), as a crashed host would; the watchdog then
        holds the arm (for `arborist device check`)."""
        self._ensure_open()
        self._log("go_silent", seconds=float(seconds))
        self.link.go_silent(seconds)

    def _latest_status(self) -> Status | None:
        with self._latest_lock:
            return self._latest

    def _serial(self) -> str:
        return self._serial_number

    def status(self) -> Status:
        """The latest state: polled now on the lockstep simulator, the poller's newest sample on a
        threaded link (never blocks on the device)."""
        self._ensure_open()
        self.link.poll()
        with self._latest_lock:
            latest = self._latest
        if latest is None:
            raise DeviceTimeout(f"{self!r}: no status received yet")
        return latest

    def now(self) -> float:
        """Robot time, s: simulated on the lockstep simulator, else wall clock since connect."""
        return self.link.now()

    def sleep(self, seconds: float) -> None:
        """Wait in robot time; on the simulator this is what makes simulated time pass."""
        if not seconds >= 0:
            raise ValueError(f"sleep: seconds must be >= 0, got {seconds}")
        self._ensure_open()
        self.link.sleep(seconds)

    # ------------------------------------------------------------------ commands
    def _setpoint_report(self, q: np.ndarray, qd: np.ndarray, enable: bool = True) -> bytes:
        # q and qd were checked (finite, inside the limits and bounds) by Robot.move_joints/stop.
        per_tick = self.units.rad_per_tick
        values = [*(q / per_tick).tolist(), *(qd / per_tick).tolist(), 1.0 if enable else 0.0]
        return self._pack_setpoint(values)

    def _send_setpoint(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.link.send_setpoint(self._setpoint_report(q, qd))

    def _hold(self, q: np.ndarray, enable: bool = True) -> None:
        self.link.request(self._setpoint_report(q, np.zeros(JOINTS), enable), state=True)

    def _exchange(self, server: str, fields: dict[str, Any] | None = None) -> dict[str, float]:
        slow = server == "calibration" and bool(fields and fields.get("store"))
        # Writing flash stalls the board for up to FLASH_WRITE_S: wait that much longer.
        timeout = {"extra_s": FLASH_WRITE_S} if slow else {}
        reply = self.link.request(self.codec.encode_request(server, fields), **timeout)
        return self.codec.decode_reply(reply, expect=server).fields

    def _send_config(self, fields: dict[str, float]) -> None:
        echo = self._exchange("pid_config", fields)
        for name, sent in fields.items():
            got = echo[name]
            if abs(got - sent) > 1e-6 * max(1.0, abs(sent)):
                raise MalformedReport(
                    f"pid_config reply does not echo {name}: sent {sent}, device has {got}"
                )

    def _calibration_request(
        self, mode: str, positions: np.ndarray, store: bool
    ) -> tuple[np.ndarray, bool]:
        fields: dict[str, Any] = {f"position[{j}]": float(positions[j]) for j in range(JOINTS)}
        fields.update(mode=mode, store=int(store))
        reply = self._exchange("calibration", fields)
        if store and not reply["stored"]:
            raise MalformedReport("the board did not confirm writing the calibration to flash")
        self.link.request(self._poll, state=True)  # the status now shows the calibrated flag
        offsets = np.array([reply[f"home_offset[{j}]"] for j in range(JOINTS)])
        return offsets, bool(reply["stored"])

    def _gripper(self, command: str) -> None:
        self._exchange("gripper", {"command": command})

    def _close(self) -> None:
        self.link.close()
