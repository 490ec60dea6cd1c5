"""`arborist calibrate camera`: calibrate a camera against a checkerboard at a known table pose."""

from __future__ import annotations

import argparse
import math
import sys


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
    return x, y


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add `calibrate camera` to the command line."""
    calibrate = subparsers.add_parser(
        "calibrate", help="calibrate the camera against a checkerboard"
    )
    sub = calibrate.add_subparsers(dest="target", metavar="TARGET", required=True)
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
        "--square-mm", type=float, default=20.0, help="square size, mm (default 20)"
    )
    camera.add_argument(
        "--board-origin",
        type=_xy,
        default=(0.24, -0.08),
        help="first inner corner X,Y on the table, m (default 0.24,-0.08)",
    )
    camera.add_argument(
        "--board-yaw-deg",
        type=float,
        default=90.0,
        help="board x axis angle from the robot x axis, deg (default 90)",
    )
    camera.add_argument("--intrinsics", help="camera YAML with known intrinsics (else estimated)")
    camera.add_argument(
        "--camera", help="sim only: the simulated camera file (default: missions/cameras/sim.yaml)"
    )
    camera.add_argument("--world", help="sim only: world to show with the board (default: empty)")
    camera.add_argument("--seed", type=int, default=0, help="sim only: render seed")
    camera.add_argument("--output", "-o", default="calibration.yaml", help="YAML file to write")
    camera.set_defaults(handler=run_camera)


def run_camera(args: argparse.Namespace) -> int:
    """Grab a frame, calibrate, save; exit 1 with a message on any error (nothing is written)."""
    from arborist.vision import CameraError, Checkerboard, VisionError, calibrate, open_camera
    from arborist.vision.camera_file import load_calibration, save_calibration
    from arborist.world import WORLDS_DIR, WorldError, load_world

    world = None
    try:
        board = Checkerboard(
            args.board[0], args.board[1], args.square_mm / 1000.0, args.board_origin,
            math.radians(args.board_yaw_deg),
        )  # fmt: skip
        if args.source == "sim":
            world = load_world(args.world or WORLDS_DIR / "empty.yaml", seed=args.seed)
            world.checkerboard = board
        with open_camera(args.source, world=world, camera_file=args.camera, seed=args.seed) as cam:
            frame = cam.read()
        matrix = distortion = None
        if args.intrinsics:
            known = load_calibration(args.intrinsics)
            if known.camera is None:
                raise CameraError(f"{args.intrinsics}: has no intrinsics")
            matrix, distortion = known.camera.matrix, known.camera.distortion
        result = calibrate(frame, board, matrix=matrix, distortion=distortion)
        save_calibration(result, args.output, name=f"calibration of {args.source}")
    except (VisionError, WorldError, OSError) as error:
        hint = ""
        if world is not None and world.objects and "checkerboard" in str(error):
            hint = (
                f"; the world {args.world} puts {len(world.objects)} objects on the table, which "
                "can hide the board's corners: calibrate with the empty world (leave out --world)"
            )
        print(f"arborist calibrate camera: {error}{hint}", file=sys.stderr)
        return 1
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
