"""`arborist device list | status | check`: the boards plugged in (with their serial numbers and
calibration), an arm's state, and its commissioning check. Also the device options that every
command talking to an arm shares (`add_device_arguments`, `connect_from_args`)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

from arborist.cli.argtypes import positive, seed
from arborist.exitcodes import EXIT_ERROR, EXIT_USAGE

SIM_FAULTS = {
    # --sim-fault KIND[:JOINT]: the simulator option it sets (fw-sim's Firmware options).
    "reversed": "reversed_motor",
    "reversed-encoder": "reversed_encoder",
    "stuck": "stuck_encoder",
    "noisy": "load_cell_noise_counts",
    "silent": "silent",
}
NOISY_COUNTS = 60.0
"""The load-cell noise (counts, 1 sigma) of `--sim-fault noisy:J`: far above a healthy cell's."""


MAX_WATCH_RATE_HZ = 1000.0
"""The fastest `device status --watch` refresh: the firmware's control rate, one status a tick."""


def _watch_rate_hz(text: str) -> float:
    value = positive(text)
    if value > MAX_WATCH_RATE_HZ:
        raise argparse.ArgumentTypeError(f"must be <= {MAX_WATCH_RATE_HZ:g} Hz, got {text!r}")
    return value


def _device_kind(text: str) -> str:
    from arborist.cli.mission import device_kind

    return device_kind(text)


def sim_fault(text: str) -> tuple[str, int | None]:
    """An argparse type for --sim-fault: KIND or KIND:JOINT (joint 0..2)."""
    kind, _, joint = text.partition(":")
    if kind not in SIM_FAULTS:
        raise argparse.ArgumentTypeError(
            f"unknown simulator fault {kind!r}; expected one of {', '.join(SIM_FAULTS)}"
        )
    if kind == "silent":
        if joint:
            raise argparse.ArgumentTypeError("silent takes no joint")
        return kind, None
    if joint not in ("0", "1", "2"):
        raise argparse.ArgumentTypeError(f"{kind} needs a joint 0..2, e.g. {kind}:1")
    return kind, int(joint)


def sim_options(faults: list[tuple[str, int | None]], description: Any) -> dict[str, Any]:
    """The simulator's Firmware options for a list of --sim-fault values (a noisy joint's
    neighbours keep the description's noise)."""
    options: dict[str, Any] = {}
    for kind, joint in faults:
        name = SIM_FAULTS[kind]
        if kind == "silent":
            options[name] = True
        elif kind == "noisy":
            healthy = [j.load_cell.noise_counts for j in description.joints]
            counts = options.setdefault(name, healthy)
            counts[joint] = NOISY_COUNTS
        else:
            options.setdefault(name, []).append(joint)
    return options


def add_device_arguments(parser: argparse.ArgumentParser, *, robot_help: str = "") -> None:
    """--device, --robot, --seed, --arm-seed and --sim-fault, as every arm command has them."""
    from arborist.cli.mission import device_kind

    parser.add_argument(
        "--device", type=device_kind, default="sim", help="sim | mock | hid | hid:SERIAL (sim)"
    )
    parser.add_argument(
        "--robot", help=robot_help or "robot description name or file (default: rbe3001)"
    )
    parser.add_argument("--seed", type=seed, default=0, help="simulator noise seed")
    parser.add_argument(
        "--arm-seed", type=seed, default=0, help="which simulated arm (its magnets and serial)"
    )
    parser.add_argument(
        "--sim-fault", type=sim_fault, action="append", default=[], metavar="KIND[:JOINT]",
        help=f"simulator only: script a fault ({', '.join(SIM_FAULTS)}), repeatable",
    )  # fmt: skip


def connect_from_args(args: argparse.Namespace, robot: Any = None, **options: Any) -> Any:
    """connect() with the device options of `add_device_arguments` (robot: overrides --robot)."""
    from arborist.drivers import connect, split_kind
    from arborist.robot import load_robot

    kind, _ = split_kind(args.device)
    description = robot if robot is not None else args.robot
    if kind == "sim":
        options.setdefault("arm_seed", args.arm_seed)
        if args.sim_fault:
            loaded = load_robot(description) if description is not None else load_robot()
            options["sim_options"] = sim_options(args.sim_fault, loaded)
    elif args.sim_fault:
        raise ValueError("--sim-fault applies to --device sim only")
    if kind == "hid" and getattr(args, "path", None):
        options["path"] = args.path
    return connect(args.device, description, seed=args.seed, **options)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `device list` and `device status`."""
    device = subparsers.add_parser("device", help="list HID boards, read an arm's status")
    commands = device.add_subparsers(dest="device_command", metavar="ACTION", required=True)

    listing = commands.add_parser(
        "list", help="the boards plugged in (USB serial number, calibration) and the sim's arm"
    )
    listing.add_argument("--arm-seed", type=seed, default=0, help="which simulated arm to show")
    listing.set_defaults(handler=_list)

    check = commands.add_parser(
        "check",
        help="commissioning check: link, calibration, encoders, polarity, limits, load cells, "
        "watchdog (exit 1 if a row fails)",
    )
    add_device_arguments(check)
    check.add_argument("--no-limits", dest="limits", action="store_false",
                       help="do not drive each joint near its limits")  # fmt: skip
    check.set_defaults(handler=_check)

    status = commands.add_parser("status", help="print one status line, or a live view")
    status.add_argument(
        "--device", type=_device_kind, default="sim", help="sim | mock | hid | hid:SERIAL"
    )
    status.add_argument("--path", help="HID device path (from `arborist device list`)")
    status.add_argument("--robot", help="robot description name or file (default: rbe3001)")
    status.add_argument("--seed", type=seed, default=0, help="simulator seed")
    status.add_argument("--watch", action="store_true", help="refresh the line until Ctrl-C")
    status.add_argument(
        "--rate-hz", type=_watch_rate_hz, default=10.0, help="refresh rate of --watch, Hz (<= 1000)"
    )
    status.add_argument(
        "--duration",
        type=positive,
        default=None,
        help="stop watching after this many robot seconds",
    )
    status.set_defaults(handler=_status)


def _calibration_state(kind: str, **options: Any) -> str:
    """'calibrated', 'NOT calibrated' or why the board could not be asked."""
    from arborist.drivers import DeviceError, connect

    try:
        with connect(kind, configure_on_connect=False, **options) as robot:
            return "calibrated" if robot.status().calibrated else "NOT calibrated"
    except DeviceError as error:
        return f"calibration unknown ({type(error).__name__})"


def _list(args: argparse.Namespace) -> int:
    from arborist.drivers import DeviceError, connect, list_hid_devices
    from arborist.drivers.codec import CODEC

    try:
        devices = list_hid_devices()
    except DeviceError as error:  # e.g. hidapi missing or refused
        print(f"arborist device list: {error}", file=sys.stderr)
        return EXIT_ERROR
    spec = CODEC.spec
    if not devices:
        print(f"no HID device {spec.vid:04x}:{spec.pid:04x} found (see docs/hardware.md)")
    for info in devices:
        path = info.get("path", b"")
        path = path.decode(errors="replace") if isinstance(path, bytes) else str(path)
        serial = info.get("serial_number") or "-"
        state = _calibration_state("hid", path=info.get("path"))
        print(
            f"{path}  {info.get('vendor_id', 0):04x}:{info.get('product_id', 0):04x}  "
            f"serial={serial}  {state}  (--device hid:{serial})  "
            f"{info.get('manufacturer_string') or ''} {info.get('product_string') or ''}".rstrip()
        )
    try:
        with connect("sim", arm_seed=args.arm_seed, configure_on_connect=False) as sim:
            state = "calibrated" if sim.status().calibrated else "NOT calibrated"
            print(f"sim  arm {args.arm_seed}  serial={sim.serial}  {state}  (--device sim)")
    except DeviceError as error:
        print(f"sim  not available: {error}")
    return 0 if devices else 1


def _check(args: argparse.Namespace) -> int:
    from arborist.drivers.commissioning import FAIL, SKIP, run_check

    def report(row) -> None:
        print(f"{row.name:12} {row.result:5} {row.detail}", flush=True)

    print(f"{'row':12} {'':5} what was seen")
    try:
        rows = run_check(lambda: connect_from_args(args), limits=args.limits, report=report)
    except ValueError as error:  # a bad option or description
        print(f"arborist device check: {error}", file=sys.stderr)
        return 2
    failed = [row.name for row in rows if row.result == FAIL]
    skipped = [row.name for row in rows if row.result == SKIP]
    passed = len(rows) - len(failed) - len(skipped)
    print(f"{passed}/{len(rows)} rows pass" + (f", {len(skipped)} skipped" if skipped else "")
          + (f"; failed: {', '.join(failed)}" if failed else ""))  # fmt: skip
    return 1 if failed else 0


def format_status(status, kind: str) -> str:
    """One line: robot time, joint angles (deg), speeds (deg/s), torques (N·m), gripper, flags."""
    deg = " ".join(f"{math.degrees(v):7.2f}" for v in status.q)
    speed = " ".join(f"{math.degrees(v):7.1f}" for v in status.qd)
    torque = " ".join(f"{v:6.3f}" for v in status.torque)
    hold = " WATCHDOG-HOLD" if status.watchdog_hold else ""
    hold += "" if status.calibrated else " UNCALIBRATED"
    return (
        f"[{kind}] t={status.time_s:8.3f} s  q=[{deg}] deg  qd=[{speed}] deg/s  "
        f"tau=[{torque}] N·m  gripper={status.gripper_opening:4.2f}  flags=0x{status.flags:04x}"
        f"{hold}"
    )


def _status(args: argparse.Namespace) -> int:
    from arborist.drivers import DeviceError, connect
    from arborist.robot import RobotDescriptionError

    options = {"path": args.path} if args.device == "hid" and args.path else {}
    try:
        robot = connect(args.device, args.robot, seed=args.seed, **options)
    except (DeviceError, RobotDescriptionError) as error:
        print(f"arborist device status: {error}", file=sys.stderr)
        return EXIT_ERROR if isinstance(error, DeviceError) else EXIT_USAGE
    try:
        with robot:
            if not args.watch:
                print(format_status(robot.status(), robot.kind))
                return 0
            period = 1.0 / args.rate_hz
            end = None if args.duration is None else robot.now() + args.duration
            live = sys.stdout.isatty()
            while end is None or robot.now() < end - 1e-9:
                line = format_status(robot.status(), robot.kind)
                print(f"\r{line}", end="", flush=True) if live else print(line)
                robot.sleep(period)
                if robot.kind == "sim":
                    time.sleep(period)  # a live view of the simulator at wall-clock pace
            if live:
                print()
            return 0
    except DeviceError as error:
        print(f"\narborist device status: {error}", file=sys.stderr)
        return EXIT_ERROR
