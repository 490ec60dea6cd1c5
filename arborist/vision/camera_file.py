"""Camera and calibration YAML files (missions/cameras/): read with file:line:col errors, and write.

A camera file gives `image_size_px`, `intrinsics` and either `pose` (position_m + look_at_m) or
`extrinsics` (rotation world->camera + translation_m); a calibration file, written by
`arborist calibrate camera`, adds `homography` (px -> table m) and `reprojection_error_mm`. Both
load as a `Calibration`. Other top-level sections (e.g. the simulator's `sim:`) are left to their
readers.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from arborist.vision.board import Checkerboard
from arborist.vision.calibration import Calibration
from arborist.vision.camera_model import PinholeCamera
from arborist.vision.errors import CalibrationError
from arborist.yamlsource import (
    FINITE_NUMBER_MESSAGES,
    FieldReader,
    Locations,
    YamlSyntaxError,
    load_yaml,
)

_SECTIONS = {
    "name", "image_size_px", "intrinsics", "pose", "extrinsics", "homography",
    "reprojection_error_mm", "board", "intrinsics_given", "sim",
}  # fmt: skip


class _Fields(FieldReader[CalibrationError]):
    """Camera-file fields; adds numpy arrays of a fixed shape (matrices, vectors)."""

    def __init__(self, locations: Locations) -> None:
        super().__init__(locations, CalibrationError, messages=FINITE_NUMBER_MESSAGES)

    def array(self, data: Any, path: tuple, key: str, shape: tuple[int, ...]) -> np.ndarray:
        """Finite numbers of exactly `shape` (nested lists), as a float array."""
        value = self.get(data, path, key)
        try:
            array = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise self.fail(
                (*path, key), f"expected numbers of shape {shape}, got {value!r}"
            ) from None
        if array.shape != shape or not np.all(np.isfinite(array)):
            raise self.fail(
                (*path, key), f"expected finite numbers of shape {shape}, got {value!r}"
            )
        return array


def parse_calibration(data: Any, locations: Locations) -> Calibration:
    """Validate parsed YAML as a camera or calibration file."""
    f = _Fields(locations)
    top = f.mapping(data, ())
    for key in top:
        if key not in _SECTIONS:
            raise f.fail((key,), f"unknown field; expected one of {', '.join(sorted(_SECTIONS))}")
    size = f.array(top, (), "image_size_px", (2,))
    width, height = int(size[0]), int(size[1])
    if width <= 0 or height <= 0 or size[0] != width or size[1] != height:
        raise f.fail(
            ("image_size_px",), f"expected two positive whole numbers, got {size.tolist()}"
        )
    camera = None
    if "intrinsics" in top:
        intr = f.mapping(top["intrinsics"], ("intrinsics",))
        p = ("intrinsics",)
        fx = f.number(intr, p, "fx_px", positive=True)
        fy = f.number(intr, p, "fy_px", positive=True)
        cx, cy = f.number(intr, p, "cx_px"), f.number(intr, p, "cy_px")
        dist = f.array(intr, p, "distortion", (5,)) if "distortion" in intr else np.zeros(5)
        if "pose" in top and "extrinsics" in top:
            raise f.fail(("pose",), "give either pose or extrinsics, not both")
        try:
            if "pose" in top:
                pose = f.mapping(top["pose"], ("pose",))
                camera = PinholeCamera.look_at(
                    f.array(pose, ("pose",), "position_m", (3,)),
                    f.array(pose, ("pose",), "look_at_m", (3,)),
                    fx_px=fx, fy_px=fy, cx_px=cx, cy_px=cy,
                    width_px=width, height_px=height, distortion=dist,
                )  # fmt: skip
            elif "extrinsics" in top:
                ext = f.mapping(top["extrinsics"], ("extrinsics",))
                matrix = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
                camera = PinholeCamera(
                    width, height, matrix, dist,
                    f.array(ext, ("extrinsics",), "rotation", (3, 3)),
                    f.array(ext, ("extrinsics",), "translation_m", (3,)),
                )  # fmt: skip
            else:
                raise f.fail(("intrinsics",), "intrinsics need a pose or extrinsics section")
        except CalibrationError as error:
            if str(error).startswith(locations.file):
                raise
            raise f.fail(("intrinsics",), str(error)) from None
    if "homography" in top:
        homography = f.array(top, (), "homography", (3, 3))
        if abs(np.linalg.det(homography)) < 1e-15:
            raise f.fail(("homography",), "the homography is singular")
    elif camera is not None:
        homography = plane_homography(camera)
    else:
        raise f.fail((), "a camera file needs intrinsics (with pose or extrinsics) or a homography")
    rms = worst = 0.0
    if "reprojection_error_mm" in top:
        err = f.mapping(top["reprojection_error_mm"], ("reprojection_error_mm",))
        rms = f.number(err, ("reprojection_error_mm",), "rms")
        worst = f.number(err, ("reprojection_error_mm",), "max")
    board = None
    if "board" in top:
        b = f.mapping(top["board"], ("board",))
        try:
            board = Checkerboard(
                f.whole(b, ("board",), "columns"),
                f.whole(b, ("board",), "rows"),
                f.number(b, ("board",), "square_m", positive=True),
                tuple(f.array(b, ("board",), "origin_m", (2,))),
                math.radians(f.number(b, ("board",), "yaw_deg")),
            )
        except CalibrationError as error:
            raise f.fail(("board",), str(error)) from None
    given = top.get("intrinsics_given", camera is not None and "reprojection_error_mm" not in top)
    if not isinstance(given, bool):
        raise f.fail(("intrinsics_given",), f"expected true or false, got {given!r}")
    return Calibration(width, height, homography, camera, rms, worst, board, given)


def plane_homography(camera: PinholeCamera) -> np.ndarray:
    """The pixel -> table (z = 0) homography of an undistorted camera."""
    r, t = camera.rotation, camera.translation_m
    to_image = camera.matrix @ np.column_stack([r[:, 0], r[:, 1], t])
    h = np.linalg.inv(to_image)
    return h / h[2, 2]


def load_calibration(path: str | Path) -> Calibration:
    """Read a camera or calibration YAML file."""
    try:
        data, locations = load_yaml(path)
    except (YamlSyntaxError, FileNotFoundError) as error:
        raise CalibrationError(str(error)) from None
    except yaml.YAMLError as error:  # e.g. a ReaderError (control character) before parsing
        raise CalibrationError(f"{path}: {error}") from None
    return parse_calibration(data, locations)


def calibration_to_yaml(calibration: Calibration, name: str = "calibration") -> str:
    """The YAML text of a calibration, readable by `load_calibration`."""

    def rows(array: np.ndarray) -> list:
        return [[float(f"{v:.10g}") for v in row] for row in np.asarray(array)]

    data: dict[str, Any] = {
        "name": name,
        "image_size_px": [calibration.width_px, calibration.height_px],
        "homography": rows(calibration.homography),
        "reprojection_error_mm": {
            "rms": round(calibration.rms_error_mm, 4),
            "max": round(calibration.max_error_mm, 4),
        },
        "intrinsics_given": calibration.intrinsics_given,
    }
    cam = calibration.camera
    if cam is not None:
        k = cam.matrix
        data["intrinsics"] = {
            "fx_px": float(k[0, 0]), "fy_px": float(k[1, 1]),
            "cx_px": float(k[0, 2]), "cy_px": float(k[1, 2]),
            "distortion": [float(v) for v in cam.distortion[:5]],
        }  # fmt: skip
        data["extrinsics"] = {
            "rotation": rows(cam.rotation),
            "translation_m": [float(f"{v:.10g}") for v in cam.translation_m],
        }
    if calibration.board is not None:
        b = calibration.board
        data["board"] = {
            "columns": b.columns, "rows": b.rows, "square_m": b.square_m,
            "origin_m": [float(v) for v in b.origin_m], "yaw_deg": math.degrees(b.yaw_rad),
        }  # fmt: skip
    header = (
        "# Camera calibration written by `arborist calibrate camera`.\n"
        "# homography: pixel -> table (x, y) m at z = 0; intrinsics/extrinsics: the camera model\n"
        "# (world = robot base frame) used to map points at other heights.\n"
    )
    return header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None)


def save_calibration(calibration: Calibration, path: str | Path, name: str = "calibration") -> None:
    """Write a calibration YAML file."""
    Path(path).write_text(calibration_to_yaml(calibration, name), encoding="utf-8")
