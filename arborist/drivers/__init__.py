"""arborist.drivers: one Robot API over the real board (hid), the firmware simulator (sim) and a
pure-Python mock (mock).

    with connect("sim", seed=1) as robot:
        robot.move_joints([0.0, 0.6, 0.2])
        robot.sleep(1.0)                      # simulated time
        print(robot.status().q)               # rad

Everything above the drivers talks to a `Robot` and cannot tell which it has, except by asking
(`robot.kind`). The wire protocol comes from firmware/protocol/protocol.yaml (see `codec`).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from arborist.drivers.base import Command, Plant, Robot
from arborist.drivers.codec import CODEC, Codec, Message
from arborist.drivers.errors import (
    DeviceDisconnected,
    DeviceError,
    DeviceNotFound,
    DeviceRejected,
    DeviceTimeout,
    FeedForwardError,
    FieldError,
    JointLimitError,
    MalformedReport,
    NotCalibrated,
    PermissionDenied,
    ProtocolSpecError,
)
from arborist.drivers.status import Status
from arborist.drivers.telemetry import Telemetry, TelemetryRecorder, load_telemetry
from arborist.robot import RobotDescription, load_robot

KINDS = ("sim", "mock", "hid")

__all__ = [
    "CODEC",
    "KINDS",
    "Codec",
    "Command",
    "DeviceDisconnected",
    "DeviceError",
    "DeviceNotFound",
    "DeviceRejected",
    "DeviceTimeout",
    "FeedForwardError",
    "FieldError",
    "JointLimitError",
    "MalformedReport",
    "Message",
    "NotCalibrated",
    "PermissionDenied",
    "Plant",
    "ProtocolSpecError",
    "Robot",
    "Status",
    "Telemetry",
    "TelemetryRecorder",
    "connect",
    "list_hid_devices",
    "load_telemetry",
    "split_kind",
]

_OPTIONS = {
    "sim": {
        "poll_ms",
        "rate_hz",
        "timeout_s",
        "configure_on_connect",
        "arm_seed",
        "sim_options",
        "persist",
    },
    "mock": {"motion", "noise", "poll_ms", "calibrated"},
    "hid": {
        "path",
        "serial",
        "vid",
        "pid",
        "timeout_ms",
        "rate_hz",
        "timeout_s",
        "hid_module",
        "configure_on_connect",
    },
}


@functools.lru_cache(maxsize=1)
def _default_description() -> RobotDescription:
    """The built-in description, parsed once (it is immutable; connections share it)."""
    return RobotDescription.default()


def _description(robot: RobotDescription | str | Path | None) -> RobotDescription:
    if robot is None:
        return _default_description()
    if isinstance(robot, RobotDescription):
        return robot
    return load_robot(robot)


def _recorder(telemetry: TelemetryRecorder | str | Path | None) -> TelemetryRecorder | None:
    if telemetry is None or isinstance(telemetry, TelemetryRecorder):
        return telemetry
    return TelemetryRecorder(telemetry)


def split_kind(kind: str) -> tuple[str, str | None]:
    """("hid", "SERIAL") from "hid:SERIAL", (kind, None) for a plain kind; ValueError naming
    the kinds for anything else."""
    base, sep, serial = kind.partition(":")
    if base not in KINDS or (sep and (base != "hid" or not serial)):
        raise ValueError(
            f"unknown device {kind!r}; expected one of {', '.join(KINDS)} or hid:SERIAL "
            "(a serial number from `arborist device list`)"
        )
    return base, serial or None


def connect(
    kind: str = "sim",
    robot: RobotDescription | str | Path | None = None,
    *,
    seed: int = 0,
    realtime: bool = False,
    telemetry: TelemetryRecorder | str | Path | None = None,
    **options: Any,
) -> Robot:
    """Connect to an arm and return its Robot.

    kind: "sim" (firmware simulator, simulated time unless `realtime`), "mock" (pure Python) or
    "hid" (the board over USB; "hid:SERIAL" picks the board with that USB serial number).
    robot: a RobotDescription, a built-in name or a description file (default: the built-in
    rbe3001). seed: the simulator's and mock's noise seed. telemetry: a CSV
    path or a TelemetryRecorder that receives every state exchange.

    Options. sim: poll_ms (lockstep status poll period, default 5), rate_hz and timeout_s
    (realtime), arm_seed (which simulated arm: its magnet offsets and serial number, default 0),
    sim_options (the simulator's fault and wiring options, e.g. {"reversed_motor": [1]}),
    persist (keep the simulated flash in the state file, default True; see
    arborist.drivers.state). mock: motion ("kinematic" or "instant"), noise (bool), poll_ms,
    calibrated (default True). hid: serial (pick the board with this USB serial number), path
    (from `arborist device list`), vid/pid (default from the spec), timeout_ms (per reply,
    default 100), rate_hz (status polling, default 500), timeout_s, hid_module (a stand-in for
    `hid`).
    """
    kind, serial = split_kind(kind)
    if serial is not None:
        options = {**options, "serial": serial}
    unknown = set(options) - _OPTIONS[kind]
    if unknown:
        raise TypeError(
            f"connect({kind!r}): unknown option(s) {', '.join(sorted(unknown))}; "
            f"accepted: {', '.join(sorted(_OPTIONS[kind]))}"
        )
    description = _description(robot)
    recorder = _recorder(telemetry)
    try:
        if kind == "mock":
            from arborist.drivers.mock import MockRobot

            return MockRobot(
                description, seed=seed, realtime=realtime, telemetry=recorder, **options
            )
        if kind == "sim":
            return _connect_sim(description, seed, realtime, recorder, robot is not None, options)
        return _connect_hid(description, recorder, options)
    except BaseException:
        if recorder is not None and recorder is not telemetry:
            recorder.close()
        raise


def _connect_sim(
    description: RobotDescription,
    seed: int,
    realtime: bool,
    recorder: TelemetryRecorder | None,
    custom_robot: bool,
    options: dict[str, Any],
) -> Robot:
    from arborist.drivers.device import DeviceRobot
    from arborist.drivers.link import LockstepLink, ThreadedLink
    from arborist.drivers.sim_transport import (
        SimPlant,
        SimTransport,
        WallClockSimTransport,
        load_firmware,
    )

    persist = bool(options.get("persist", True))
    firmware = load_firmware(
        seed,
        description.source if custom_robot else None,
        arm_seed=int(options.get("arm_seed", 0)),
        persist=persist,
        options=options.get("sim_options"),
    )
    configure = options.pop("configure_on_connect", True)
    if realtime:
        transport = WallClockSimTransport(firmware, persist=persist)
        rate_hz = options.get("rate_hz", 500.0)
        timeout_s = options.get("timeout_s", 0.5)

        def make_link(poll, on_state):
            return ThreadedLink(transport, poll, on_state, rate_hz=rate_hz, timeout_s=timeout_s)
    else:
        transport = SimTransport(firmware, persist=persist)
        poll_ms = options.get("poll_ms", 5)

        def make_link(poll, on_state):
            return LockstepLink(transport, poll, on_state, poll_ms=poll_ms)

    return DeviceRobot(
        "sim",
        description,
        make_link,
        plant=SimPlant(firmware),
        telemetry=recorder,
        configure_on_connect=configure,
        serial=transport.serial,
    )


def _connect_hid(
    description: RobotDescription, recorder: TelemetryRecorder | None, options: dict[str, Any]
) -> Robot:
    from arborist.drivers.device import DeviceRobot
    from arborist.drivers.hid_transport import HidTransport, choose_device
    from arborist.drivers.link import ThreadedLink

    spec = CODEC.spec
    vid, pid = options.get("vid", spec.vid), options.get("pid", spec.pid)
    path, serial = choose_device(
        vid, pid, path=options.get("path"), serial=options.get("serial"),
        hid_module=options.get("hid_module"),
    )  # fmt: skip
    transport = HidTransport(
        vid,
        pid,
        path=path,
        timeout_ms=options.get("timeout_ms", 100),
        report_bytes=spec.report_bytes,
        error_id=CODEC.error_id,
        hid_module=options.get("hid_module"),
    )
    rate_hz = options.get("rate_hz", 500.0)
    timeout_s = options.get("timeout_s", 0.5)

    def make_link(poll, on_state):
        return ThreadedLink(transport, poll, on_state, rate_hz=rate_hz, timeout_s=timeout_s)

    try:
        return DeviceRobot(
            "hid",
            description,
            make_link,
            plant=None,
            telemetry=recorder,
            configure_on_connect=options.get("configure_on_connect", True),
            serial=serial,
        )
    except BaseException:
        transport.close()
        raise


def list_hid_devices(hid_module: Any = None) -> list[dict[str, Any]]:
    """The USB HID devices with the protocol spec's VID/PID (hidapi's enumerate records)."""
    from arborist.drivers.hid_transport import list_devices

    return list_devices(CODEC.spec.vid, CODEC.spec.pid, hid_module)
