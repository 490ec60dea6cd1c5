"""USB HID transport through hidapi (`import hid`): one 64-byte report out, one back.

hidapi needs a leading report-ID byte (0x00, the firmware uses unnumbered reports) on every write.
Before each exchange, stale input reports (late answers to an earlier, timed-out request) are
drained so a reply always belongs to its request. Every read has a timeout. A failed open is told
apart as "not found" or "no permission" (the udev rule in docs/udev/99-arborist.rules), and an
unplug mid-run (read or write raising OSError or returning -1) raises DeviceDisconnected.
"""

from __future__ import annotations

import os
import struct
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from arborist.drivers.errors import (
    DeviceDisconnected,
    DeviceNotFound,
    DeviceTimeout,
    PermissionDenied,
)

REPORT_ID = 0x00
UDEV_RULE = "docs/udev/99-arborist.rules"
UDEV_HINT = (
    f"install the udev rule: sudo cp {UDEV_RULE} /etc/udev/rules.d/ && "
    "sudo udevadm control --reload-rules && sudo udevadm trigger, then replug the board "
    "(see docs/hardware.md)"
)
MAX_DRAIN = 64
"""At most this many stale reports are discarded before an exchange (the board sends 1 per ms)."""


def _hid_module(hid_module: ModuleType | None) -> ModuleType:
    if hid_module is not None:
        return hid_module
    try:
        import hid
    except ImportError as error:
        raise DeviceNotFound(
            f"the hidapi package is not importable ({error}); pip install hidapi"
        ) from None
    return hid


def list_devices(vid: int, pid: int, hid_module: ModuleType | None = None) -> list[dict[str, Any]]:
    """hidapi's device records (path, serial_number, product_string, ...) matching VID/PID."""
    return list(_hid_module(hid_module).enumerate(vid, pid))


def _text(value: Any) -> str:
    return value.decode(errors="replace") if isinstance(value, bytes) else str(value or "")


def choose_device(
    vid: int,
    pid: int,
    *,
    path: bytes | str | None = None,
    serial: str | None = None,
    hid_module: ModuleType | None = None,
) -> tuple[bytes | str | None, str]:
    """(path to open, USB serial number) of the board to use: the one with `serial` if given
    (DeviceNotFound listing the serials present otherwise), the one at `path`, else the first.

    With no board present the path is None, so opening reports "not found" as usual.
    """
    try:
        present = list_devices(vid, pid, hid_module)
    except OSError:
        present = []
    if serial is not None:
        for info in present:
            if _text(info.get("serial_number")) == serial:
                return info.get("path"), serial
        seen = ", ".join(_text(i.get("serial_number")) or "(none)" for i in present) or "none"
        raise DeviceNotFound(
            f"no HID device {vid:04x}:{pid:04x} with serial number {serial!r} "
            f"(serial numbers present: {seen}; `arborist device list` shows them)"
        )
    if path is not None:
        wanted = path.encode() if isinstance(path, str) else path
        for info in present:
            if info.get("path") == wanted:
                return path, _text(info.get("serial_number"))
        return path, ""
    if present:
        return None, _text(present[0].get("serial_number"))
    return None, ""


class HidTransport:
    """An open HID device exchanging fixed-size reports.

    Opens `path` (bytes or str, from `list_devices`) if given, else the first device with `vid` and
    `pid`. `timeout_ms` bounds the wait for each reply. Replies whose ID is neither the request's
    nor `error_id` are stale and skipped. `hid_module` replaces `hid` (tests).
    """

    def __init__(
        self,
        vid: int,
        pid: int,
        *,
        path: bytes | str | None = None,
        timeout_ms: int = 100,
        report_bytes: int = 64,
        error_id: int | None = None,
        hid_module: ModuleType | None = None,
    ):
        if timeout_ms <= 0:
            raise ValueError(f"timeout_ms must be > 0, got {timeout_ms}")
        self.vid, self.pid = vid, pid
        self.timeout_ms = timeout_ms
        self.report_bytes = report_bytes
        self._error_head = None if error_id is None else struct.pack("<I", error_id)
        self._hid = _hid_module(hid_module)
        self.path = path.encode() if isinstance(path, str) else path
        self._device = self._open()
        self.drained = 0
        """Stale reports discarded so far (a diagnostic)."""

    def _describe(self) -> str:
        if self.path is not None:
            return f"HID device at {self.path.decode(errors='replace')}"
        return f"HID device {self.vid:04x}:{self.pid:04x}"

    def _open(self) -> Any:
        device = self._hid.device()
        try:
            if self.path is not None:
                device.open_path(self.path)
            else:
                device.open(self.vid, self.pid)
        except OSError as error:
            raise self._open_error(error) from None
        try:
            # Non-blocking, so read(n, 0) (hidapi's hid_read) returns at once when draining;
            # reads with a timeout use hid_read_timeout, which waits up to that timeout.
            device.set_nonblocking(True)
        except OSError as error:
            device.close()
            raise DeviceDisconnected(f"{self._describe()}: cannot configure: {error}") from None
        return device

    def _open_error(self, error: OSError) -> Exception:
        """Tell 'absent' from 'present but not permitted' (hidapi says only 'open failed')."""
        try:
            present = self._hid.enumerate(self.vid, self.pid)
        except OSError:
            present = []
        if self.path is not None:
            paths = {d.get("path") for d in present}
            node = Path(self.path.decode(errors="replace"))
            exists = self.path in paths or node.exists()
            denied = node.exists() and not os.access(node, os.R_OK | os.W_OK)
        else:
            exists = bool(present)
            nodes = [Path(d["path"].decode(errors="replace")) for d in present if d.get("path")]
            denied = any(n.exists() and not os.access(n, os.R_OK | os.W_OK) for n in nodes)
        if exists:
            cause = (
                "this user lacks read/write permission" if denied else "most likely a permission"
            )
            return PermissionDenied(
                f"{self._describe()} is present but cannot be opened ({error}): {cause} "
                f"problem (or another program holds it); {UDEV_HINT}"
            )
        return DeviceNotFound(
            f"no {self._describe()} found (is the NUCLEO board plugged in by its USB user port, "
            f"and flashed with the arborist firmware? `arborist device list` shows what is seen)"
        )

    def exchange_slow(self, report: bytes, extra_s: float) -> bytes:
        """`exchange` for a request the board takes up to `extra_s` longer to answer."""
        return self.exchange(report, timeout_ms=self.timeout_ms + int(extra_s * 1000.0))

    def exchange(self, report: bytes, timeout_ms: int | None = None) -> bytes:
        """Send one report and return the device's reply to it (within `timeout_ms`, default
        the transport's).

        Replies carrying another server ID than the request (stale ones that slipped past the
        drain) are discarded; the device's error replies (ID 99) are returned for the codec.
        """
        timeout_ms = self.timeout_ms if timeout_ms is None else timeout_ms
        device = self._device
        if device is None:
            raise DeviceDisconnected(f"{self._describe()} is closed")
        self._drain(device)
        try:
            written = device.write(bytes((REPORT_ID,)) + bytes(report))
        except (OSError, ValueError) as error:
            raise DeviceDisconnected(
                f"{self._describe()}: write failed ({error}); unplugged?"
            ) from None
        if written is not None and written < 0:
            raise DeviceDisconnected(f"{self._describe()}: write failed (-1); unplugged?")
        want = report[:4]
        deadline = time.monotonic() + timeout_ms / 1000.0
        while True:
            remaining_ms = int((deadline - time.monotonic()) * 1000.0)
            if remaining_ms <= 0:
                raise DeviceTimeout(
                    f"{self._describe()}: no reply to server "
                    f"{struct.unpack('<I', bytes(want))[0]} within {timeout_ms} ms"
                )
            reply = self._read(device, max(1, remaining_ms))
            if not reply:
                continue
            head = reply[:4]
            if head == want or head == self._error_head or len(reply) < 4:
                return reply
            self.drained += 1

    def _read(self, device: Any, timeout_ms: int) -> bytes:
        try:
            data = device.read(self.report_bytes, timeout_ms)
        except (OSError, ValueError) as error:
            raise DeviceDisconnected(
                f"{self._describe()}: read failed ({error}); unplugged?"
            ) from None
        if data is None or (isinstance(data, int) and data < 0):
            raise DeviceDisconnected(f"{self._describe()}: read failed (-1); unplugged?")
        return bytes(data)

    def _drain(self, device: Any) -> None:
        for _ in range(MAX_DRAIN):
            if not self._read(device, 0):
                return
            self.drained += 1

    def close(self) -> None:
        """Close the device (idempotent)."""
        device, self._device = self._device, None
        if device is not None:
            try:
                device.close()
            except OSError:
                pass
