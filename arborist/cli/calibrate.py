"""`arborist calibrate arm | load-cells | camera`: bring-up calibrations, each written to a file.

`calibrate arm` homes the encoders at the calibration pose and `calibrate load-cells` fits each
joint's load-cell offset and scale; both write into the user's own robot description (a copy,
created from the packaged one if missing). `calibrate camera` saves a pixel->table calibration.
"""

from __future__ import annotations

import argparse
import datetime
import math
import sys
from pathlib import Path
from typing import Any

from arborist.cli.argtypes import finite, positive, seed
from arborist.cli.outputs import check_writable
from arborist.exitcodes import EXIT_ERROR, EXIT_FAILURE, EXIT_USAGE


def _pattern(text: str) -> tuple[int, int]:
    try:
        columns, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected COLUMNSxROWS inner corners, e.g. 9x6, got {text!r}"
        ) from None
    return columns, rows


def _xy(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected X,Y in metres, e.g. 0.24,-0.08, got {text!r}"
        ) from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise argparse.ArgumentTypeError(f"X,Y must be finite numbers, got {text!r}")
    return x, y


ROBOT_COPY_HELP = (
    "your robot description file, written with the result (created from the packaged one if "
    "missing; default arm-SERIAL.yaml here)"
)


def _register_arm(sub: argparse._SubParsersAction) -> None:
    from arborist.cli.device import add_device_arguments

    arm = sub.add_parser(
        "arm",
        help="home the encoders at the calibration pose, store them on the board and in --robot",
        description="Put the arm in the calibration pose (DH zero: upper arm horizontal, forearm "
        "straight down), hold it still; the readings are averaged and sent to the board's "
        "calibration server, checked to read zero, stored in the board's flash and written into "
        "your robot description. Running it again in the same pose changes nothing.",
    )
    add_device_arguments(arm, robot_help=ROBOT_COPY_HELP)
    arm.add_argument("--yes", action="store_true", help="do not wait for Enter (tests, CI, sim)")
    arm.add_argument("--force", action="store_true",
                     help="re-calibrate a calibrated arm that reads far from the pose")  # fmt: skip
    arm.add_argument("--average-s", type=positive, default=0.5, help="averaging window, s (0.5)")
    arm.set_defaults(handler=run_arm)


def _register_load_cells(sub: argparse._SubParsersAction) -> None:
    from arborist.cli.device import add_device_arguments

    cells = sub.add_parser(
        "load-cells",
        help="fit each joint's load-cell offset and scale from known masses at the tool",
        description="At a known pose, read the load cells empty, then with each known mass at "
        "the tool (on the simulator the command hangs it; on a real arm you do), then empty "
        "again. Fits offset and scale per joint by least squares through the kinematics, reports "
        "their uncertainty, the noise floor and whether the mission's weight classes can be told "
        "apart, and writes the result into your robot description (after `calibrate arm`).",
    )
    add_device_arguments(cells, robot_help=ROBOT_COPY_HELP)
    cells.add_argument("--mass-kg", type=float, action="append", default=[],
                       help="a known mass at the tool, kg (repeatable; e.g. 0.25)")  # fmt: skip
    cells.add_argument("--pose-deg", type=finite, nargs=3, default=[0.0, 60.0, 30.0],
                       metavar=("Q1", "Q2", "Q3"),
                       help="the pose to calibrate at, deg (weighing pose 0 60 30)")  # fmt: skip
    cells.add_argument("--average-s", type=positive, default=2.0,
                       help="averaging window per reading, s (2)")  # fmt: skip
    cells.add_argument("--mission", type=Path,
                       help="a mission whose sorting.weight_classes_g to check")  # fmt: skip
    cells.add_argument("--window-s", type=positive, default=0.3,
                       help="the weigh node's averaging window to judge, s (0.3)")  # fmt: skip
    cells.add_argument("--yes", action="store_true", help="do not wait for Enter (tests, CI)")
    cells.set_defaults(handler=run_load_cells)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `calibrate arm`, `calibrate load-cells` and `calibrate camera` to the command line."""
    calibrate = subparsers.add_parser(
        "calibrate", help="calibrate the arm's encoders, its load cells or the camera"
    )
    sub = calibrate.add_subparsers(dest="target", metavar="TARGET", required=True)
    _register_arm(sub)
    _register_load_cells(sub)
    camera = sub.add_parser(
        "camera",
        help="find a checkerboard at a known pose and save the pixel->table calibration",
        description="Find a checkerboard lying at a known pose in the robot frame, compute the "
        "pixel->table mapping and save it as YAML for missions; reports the error in mm.",
    )
    camera.add_argument(
        "--source", default="sim", help="sim | camera INDEX | device/video/image-folder PATH"
    )
    camera.add_argument(
        "--board", type=_pattern, default=(9, 6), help="inner corners COLSxROWS (default 9x6)"
    )
    camera.add_argument(
        "--square-mm", type=positive, default=20.0, help="square size, mm (default 20)"
    )
    camera.add_argument(
        "--board-origin",
        type=_xy,
        default=(0.24, -0.08),
        help="first inner corner X,Y on the table, m (default 0.24,-0.08)",
    )
    camera.add_argument(
        "--board-yaw-deg",
        type=finite,
        default=90.0,
        help="board x axis angle from the robot x axis, deg (default 90)",
    )
    camera.add_argument("--intrinsics", help="camera YAML with known intrinsics (else estimated)")
    camera.add_argument(
        "--camera", help="sim only: the simulated camera file (default: missions/cameras/sim.yaml)"
    )
    camera.add_argument("--world", help="sim only: world to show with the board (default: empty)")
    camera.add_argument("--seed", type=seed, default=0, help="sim only: render seed")
    camera.add_argument("--output", "-o", default="calibration.yaml", help="YAML file to write")
    camera.set_defaults(handler=run_camera)


def run_camera(args: argparse.Namespace) -> int:
    """Grab a frame, calibrate, save; nothing is written unless it succeeds. Exit 2 for a wrong
    option or file (checked before the camera opens), 3 if the camera cannot be opened or read,
    1 if no calibration comes out of the frame (e.g. the board is not found)."""
    from arborist.vision import CameraError, Checkerboard, VisionError, calibrate, open_camera
    from arborist.vision.camera_file import load_calibration, save_calibration
    from arborist.world import WORLDS_DIR, WorldError, load_world

    world = None
    try:
        check_writable("--output", args.output)
        board = Checkerboard(
            args.board[0], args.board[1], args.square_mm / 1000.0, args.board_origin,
            math.radians(args.board_yaw_deg),
        )  # fmt: skip
        if args.source == "sim":
            world = load_world(args.world or WORLDS_DIR / "empty.yaml", seed=args.seed)
            world.checkerboard = board
        matrix = distortion = None
        if args.intrinsics:
            known = load_calibration(args.intrinsics)
            if known.camera is None:
                raise CameraError(f"{args.intrinsics}: has no intrinsics")
            matrix, distortion = known.camera.matrix, known.camera.distortion
    except (VisionError, WorldError, OSError, ValueError) as error:
        return _fail("camera", str(error), EXIT_USAGE)
    try:
        with open_camera(args.source, world=world, camera_file=args.camera, seed=args.seed) as cam:
            frame = cam.read()
    except CameraError as error:
        return _fail("camera", str(error), EXIT_ERROR)
    except (VisionError, WorldError, OSError) as error:  # e.g. a bad --camera file
        return _fail("camera", str(error), EXIT_USAGE)
    try:
        result = calibrate(frame, board, matrix=matrix, distortion=distortion)
    except VisionError as error:
        hint = ""
        if world is not None and world.objects and "checkerboard" in str(error):
            hint = (
                f"; the world {args.world} puts {len(world.objects)} objects on the table, which "
                "can hide the board's corners: calibrate with the empty world (leave out --world)"
            )
        return _fail("camera", f"{error}{hint}", EXIT_FAILURE)
    try:
        Path(args.output).parent.mkdir(parents=True, exist_ok=True)
        save_calibration(result, args.output, name=f"calibration of {args.source}")
    except OSError as error:
        problem = error.strerror or error
        return _fail("camera", f"cannot write {args.output}: {problem}", EXIT_USAGE)
    cam_pos = result.camera.position_m if result.camera is not None else None
    print(f"board {board.columns}x{board.rows} found; intrinsics "
          f"{'given' if result.intrinsics_given else 'estimated'}")  # fmt: skip
    if cam_pos is not None:
        print(
            f"camera at ({cam_pos[0]:.4f}, {cam_pos[1]:.4f}, {cam_pos[2]:.4f}) m in the robot frame"
        )
    print(f"reprojection error on the table: rms {result.rms_error_mm:.3f} mm, "
          f"max {result.max_error_mm:.3f} mm")  # fmt: skip
    print(f"wrote {args.output}")
    return 0


def _fail(command: str, message: str, status: int) -> int:
    print(f"arborist calibrate {command}: {message}", file=sys.stderr)
    return status


def open_with_copy(args: argparse.Namespace, *, create: bool) -> tuple[Any, Path]:
    """Connect with the user's description copy (--robot, or arm-SERIAL.yaml for the board's
    serial): (robot, path). The copy is created from the packaged description if missing and
    `create`; it is loaded before the arm is configured, so its polarity is what is sent."""
    from arborist.cli.device import connect_from_args
    from arborist.drivers.description_file import user_copy

    if args.robot:
        path = user_copy(args.robot, create=create)
        return connect_from_args(args, robot=path), path
    with connect_from_args(args, configure_on_connect=False) as probe:
        serial = probe.serial or "unknown"
    path = user_copy(f"arm-{serial}.yaml", create=create)
    return connect_from_args(args, robot=path), path


def _wait_for_pose(robot: Any, args: argparse.Namespace) -> None:
    from arborist.drivers.homing import POSE_TEXT

    if robot.kind != "hid":
        print(f"the simulated arm powers up in the calibration pose ({POSE_TEXT})")
        return
    print(f"Put the arm in the calibration pose: {POSE_TEXT}.")
    print("The docs/hardware.md picture shows it. Hold it still.")
    if not args.yes:
        input("Press Enter when it is there (Ctrl-C to stop) ")


def run_arm(args: argparse.Namespace) -> int:
    """Calibrate the arm and write its home offsets; exit 1 with a message on any error."""
    from arborist.drivers import DeviceError
    from arborist.drivers.description_file import DescriptionFileError, write_fields
    from arborist.drivers.homing import CalibrationError, calibrate_arm

    try:
        robot, path = open_with_copy(args, create=True)
    except DeviceError as error:
        return _fail("arm", str(error), EXIT_ERROR)
    except (DescriptionFileError, ValueError) as error:
        return _fail("arm", str(error), EXIT_USAGE)
    try:
        with robot:
            _wait_for_pose(robot, args)
            result = calibrate_arm(robot, average_s=args.average_s, force=args.force)
            ticks = robot.description.encoder_ticks_per_rev
            offsets = [round(float(v) % ticks, 3) for v in result.home_offset_ticks]
            previous = robot.description.calibration
            same = previous is not None and list(previous.home_offset_ticks) == offsets
            if not same:
                today = datetime.datetime.now(datetime.UTC).date().isoformat()
                write_fields(path, {("calibration",): {"home_offset_ticks": offsets,
                                                       "date": today}})  # fmt: skip
    except DeviceError as error:
        return _fail("arm", str(error), EXIT_ERROR)
    except CalibrationError as error:  # e.g. the arm is away from the calibration pose
        return _fail("arm", str(error), EXIT_FAILURE)
    except DescriptionFileError as error:
        return _fail("arm", str(error), EXIT_USAGE)
    print(f"arm {robot.serial}: home offsets {offsets} ticks "
          f"(spread while averaging {result.spread_ticks.round(1).tolist()} ticks)")  # fmt: skip
    print(f"the pose reads {[round(math.degrees(v), 3) for v in result.reading_rad]} deg")
    if not result.changed:
        print("already calibrated in this pose: nothing changed on the board")
    print("stored in the board's flash" if result.stored else "NOT stored in the board's flash")
    print(f"{'unchanged' if same else 'wrote'} {path}")
    return 0


def _weight_classes(path: Path) -> tuple[dict[str, tuple[float, float]], float]:
    """sorting.weight_classes_g and rate_hz of a mission file (ValueError naming the file)."""
    from arborist.yamlsource import YamlSyntaxError, load_yaml

    try:
        data, locations = load_yaml(path)
    except (YamlSyntaxError, OSError) as error:
        raise ValueError(str(error)) from None
    classes = (
        (data.get("sorting") or {}).get("weight_classes_g") if isinstance(data, dict) else None
    )
    if not isinstance(classes, dict) or not classes:
        raise ValueError(f"{path}: has no sorting.weight_classes_g to check")
    try:
        spans = {str(k): (float(v[0]), float(v[1])) for k, v in classes.items()}
    except (TypeError, ValueError, IndexError):
        where = locations.of(("sorting", "weight_classes_g"))
        raise ValueError(f"{where}: weight classes must be name: [low_g, high_g]") from None
    return spans, float(data.get("rate_hz", 100))


def _hang(robot: Any, mass_kg: float, args: argparse.Namespace) -> None:
    """Put `mass_kg` at the tool: the simulated world's hook on sim/mock, the user's hands on hid;
    the firmware is told, so its gravity feed-forward holds it."""
    if robot.plant is not None:
        robot.plant.set_payload(mass_kg)
    elif mass_kg > 0:
        print(f"Hang the {mass_kg:g} kg mass at the tool (the gripper's centre).")
        if not args.yes:
            input("Press Enter when it hangs still ")
    else:
        print("Take the mass off the tool.")
        if not args.yes:
            input("Press Enter when the tool is empty ")
    robot.set_payload(mass_kg)
    robot.sleep(0.5)  # let the arm settle under the new load


def run_load_cells(args: argparse.Namespace) -> int:
    """Calibrate the load cells and write them into the description; exit 1 if the weight
    classes cannot be told apart or the fit fails, 2 for wrong options or files, 3 for the
    device."""
    import numpy as np

    from arborist.drivers import DeviceError
    from arborist.drivers.description_file import DescriptionFileError, write_fields
    from arborist.drivers.load_cells import (
        LoadCellCalibrationError,
        check_masses,
        fit_joints,
        mass_resolution,
        read_counts,
    )
    from arborist.drivers.moves import MoveError, move_to
    from arborist.kinematics import Arm

    try:
        check_masses(args.mass_kg)
        classes, rate_hz = _weight_classes(args.mission) if args.mission else ({}, 100.0)
        robot, path = open_with_copy(args, create=False)
    except DeviceError as error:
        return _fail("load-cells", str(error), EXIT_ERROR)
    except (DescriptionFileError, LoadCellCalibrationError, ValueError) as error:
        return _fail("load-cells", str(error), EXIT_USAGE)  # the masses, options or files
    try:
        with robot:
            if not robot.status().calibrated:
                raise LoadCellCalibrationError(
                    "the arm is not calibrated: run `arborist calibrate arm` first"
                )
            pose = np.radians(args.pose_deg)
            move_to(robot, pose)
            robot.sleep(0.5)
            readings = [read_counts(robot, 0.0, args.average_s)]
            for mass in args.mass_kg:
                _hang(robot, mass, args)
                readings.append(read_counts(robot, mass, args.average_s))
            _hang(robot, 0.0, args)
            after = read_counts(robot, 0.0, args.average_s)
            arm = Arm(robot.description)
            samples = int(robot.settings["load_cell_samples"])
            default_scale = robot.units.scale_nm_per_count
            fits = fit_joints(arm, [*readings, after], samples, default_scale)
            hysteresis = after.mean_counts - readings[0].mean_counts
            replies = max(1, round(args.window_s * rate_hz))
            resolution = mass_resolution(
                arm, readings[0].q_rad, fits, samples, replies, hysteresis, classes
            )
            today = datetime.datetime.now(datetime.UTC).date().isoformat()
            values, notes = {}, {}
            for j, fit in enumerate(fits):
                cell = {"offset_counts": round(fit.offset_counts, 2),
                        "scale_nm_per_count": float(f"{fit.scale_nm_per_count:.6g}"),
                        "noise_counts": round(max(fit.noise_counts, 0.01), 2)}  # fmt: skip
                values[("joints", j, "load_cell")] = cell
                scale_note = (
                    f"scale ±{fit.scale_sigma_nm_per_count:.2g}" if fit.scaled
                    else "scale kept (this joint does not feel a vertical load)"
                )  # fmt: skip
                notes[("joints", j, "load_cell")] = (
                    f"arborist calibrate load-cells: {today}, offset ±"
                    f"{fit.offset_sigma_counts:.2g} counts, {scale_note}"
                )
            write_fields(path, values, notes)
    except (DeviceError, MoveError) as error:
        return _fail("load-cells", str(error), EXIT_ERROR)
    except LoadCellCalibrationError as error:  # e.g. a cell that does not feel the load
        return _fail("load-cells", str(error), EXIT_FAILURE)
    except DescriptionFileError as error:
        return _fail("load-cells", str(error), EXIT_USAGE)
    names = [j.name for j in robot.description.joints]
    print(f"{'joint':10} {'offset counts':>18} {'scale N·m/count':>26} {'noise counts':>13}")
    for name, fit in zip(names, fits, strict=True):
        scale = (f"{fit.scale_nm_per_count:.6f} ± {fit.scale_sigma_nm_per_count:.1e}"
                 if fit.scaled else f"{fit.scale_nm_per_count:.5f} (kept)")  # fmt: skip
        print(f"{name:10} {fit.offset_counts:9.1f} ± {fit.offset_sigma_counts:6.2f} "
              f"{scale:>26} {fit.noise_counts:13.2f}")  # fmt: skip
    print(f"hysteresis (empty before vs after): {hysteresis.round(2).tolist()} counts")
    print(f"weighing with {resolution.replies} status replies averaged: 1 sigma "
          f"{resolution.sigma_g:.1f} g, hysteresis {resolution.hysteresis_g:.1f} g, "
          f"resolution ±{resolution.resolution_g:.1f} g")  # fmt: skip
    for name, ok in resolution.classes.items():
        low, high = classes[name]
        verdict = "can be told apart" if ok else "CANNOT be told apart (average longer)"
        print(f"  class {name} [{low:g}, {high:g}) g: {verdict}")
    print(f"wrote {path}")
    return 0 if resolution.separable else 1
