"""Camera calibration against a checkerboard lying at a known pose on the table.

`calibrate` finds the board, orders its corners unambiguously (the board has no half-turn
symmetry), fits the pixel->table homography, and recovers the camera's pose: with solvePnP when
intrinsics are given, otherwise by estimating a simple pinhole (square pixels, principal point
at the image centre, no distortion) from the single view. The full camera model lets objects be
located at their own height. Errors are reported in mm on the table.
"""

from __future__ import annotations

import msgspec
import numpy as np  # OpenCV is imported where it is used: loading this module must stay cheap

from arborist.vision.board import Checkerboard
from arborist.vision.camera_model import PinholeCamera
from arborist.vision.errors import CalibrationError


def normalise_corners(corners: np.ndarray) -> np.ndarray:
    """Corner arrays as (N, 2) float64: OpenCV 4.x returns (N, 1, 2), 5.x returns (N, 2)."""
    array = np.asarray(corners, dtype=np.float64)
    if array.ndim == 3 and array.shape[1:] == (1, 2):
        return array.reshape(-1, 2)
    if array.ndim == 2 and array.shape[1] == 2:
        return array.copy()
    raise CalibrationError(
        f"unexpected corner array shape {array.shape}; expected (N, 2) or (N, 1, 2)"
    )


def _gray(frame: np.ndarray) -> np.ndarray:
    import cv2

    if frame.ndim == 2:
        return frame
    if frame.ndim == 3 and frame.shape[2] == 3:
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    raise CalibrationError(f"expected a BGR or grey image, got shape {frame.shape}")


def _orient(corners: np.ndarray, gray: np.ndarray, columns: int, rows: int) -> np.ndarray:
    """Reorder corners so index 0 is the corner whose outer diagonal square is black.

    Of the four orderings of a rows x columns grid (identity, reversed rows, reversed columns,
    both), keep those in which the board's x->y turn appears clockwise in the image (the board is
    seen from above, image y points down), then pick the one with a dark outer square at corner 0.
    """
    grid = corners.reshape(rows, columns, 2)
    candidates = [grid, grid[::-1, :], grid[:, ::-1], grid[::-1, ::-1]]
    best, best_level = None, np.inf
    h, w = gray.shape
    for cand in candidates:
        p0, px, py = cand[0, 0], cand[0, 1], cand[1, 0]
        ex, ey = px - p0, py - p0
        if ex[0] * ey[1] - ex[1] * ey[0] >= 0:
            continue
        centre = p0 - 0.5 * ex - 0.5 * ey
        u, v = round(centre[0]), round(centre[1])
        if not (1 <= u < w - 1 and 1 <= v < h - 1):
            continue
        level = float(gray[v - 1 : v + 2, u - 1 : u + 2].mean())
        if level < best_level:
            best, best_level = cand, level
    if best is None:
        raise CalibrationError(
            "cannot tell the board's orientation (its outer squares are not visible)"
        )
    return best.reshape(-1, 2)


def find_board(frame: np.ndarray, board: Checkerboard) -> np.ndarray:
    """The board's inner corners (N, 2) px, sub-pixel, in the order of `board.corners_m()`."""
    import cv2

    gray = _gray(frame)
    pattern = (board.columns, board.rows)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    found, corners = cv2.findChessboardCorners(gray, pattern, flags=flags)
    if not found or corners is None:
        raise CalibrationError(
            f"no {board.columns}x{board.rows} checkerboard (inner corners) found in the "
            f"{gray.shape[1]}x{gray.shape[0]} image"
        )
    refined = cv2.cornerSubPix(
        gray,
        normalise_corners(corners).astype(np.float32).reshape(-1, 1, 2),
        (5, 5),
        (-1, -1),
        (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-3),
    )
    return _orient(normalise_corners(refined), gray, board.columns, board.rows)


class Calibration(msgspec.Struct, frozen=True):
    """Pixel->table mapping: homography (px -> table m at z = 0) and, usually, a full camera model.

    `rms_error_mm` / `max_error_mm`: board corners mapped back to the table vs their true place.
    """

    width_px: int
    height_px: int
    homography: np.ndarray
    camera: PinholeCamera | None
    rms_error_mm: float
    max_error_mm: float
    board: Checkerboard | None = None
    intrinsics_given: bool = False

    def to_table(self, pixels: np.ndarray, z_m: float | np.ndarray = 0.0) -> np.ndarray:
        """Pixels (N, 2) -> table (x, y) m of points at height z_m (perspective-correct)."""
        import cv2

        px = np.asarray(pixels, float).reshape(-1, 2)
        if self.camera is not None:
            return self.camera.pixel_to_plane(px, z_m)[:, :2]
        if np.any(np.asarray(z_m) != 0):
            raise CalibrationError(
                "this calibration is a homography only and maps the table plane (z = 0); "
                "recalibrate with intrinsics to locate points above the table"
            )
        mapped = cv2.perspectiveTransform(px.reshape(-1, 1, 2), self.homography)
        return mapped.reshape(-1, 2)


def _errors_mm(mapped_xy: np.ndarray, truth_xy: np.ndarray) -> tuple[float, float]:
    dist = np.linalg.norm(mapped_xy - truth_xy, axis=1) * 1000.0
    return float(np.sqrt(np.mean(dist**2))), float(dist.max())


def _estimate_camera(
    corners_px: np.ndarray, world: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """K, distortion, rvec, tvec from one view.

    Model: square pixels, principal point at the image centre, no distortion.
    """
    import cv2

    guess = np.array([[float(width), 0, width / 2], [0, float(width), height / 2], [0, 0, 1]])
    flags = (
        cv2.CALIB_USE_INTRINSIC_GUESS
        | cv2.CALIB_FIX_PRINCIPAL_POINT
        | cv2.CALIB_FIX_ASPECT_RATIO
        | cv2.CALIB_ZERO_TANGENT_DIST
        | cv2.CALIB_FIX_K1
        | cv2.CALIB_FIX_K2
        | cv2.CALIB_FIX_K3
    )
    _, matrix, dist, rvecs, tvecs = cv2.calibrateCamera(
        [world.astype(np.float32)],
        [corners_px.astype(np.float32).reshape(-1, 1, 2)],
        (width, height),
        guess,
        np.zeros(5),
        flags=flags,
    )
    return matrix, dist.reshape(-1), np.asarray(rvecs[0]), np.asarray(tvecs[0])


def calibrate(
    frame: np.ndarray,
    board: Checkerboard,
    *,
    matrix: np.ndarray | None = None,
    distortion: np.ndarray | None = None,
) -> Calibration:
    """Calibrate from one frame showing `board`; pass `matrix` (K) to use known intrinsics."""
    import cv2

    height, width = frame.shape[:2]
    corners = find_board(frame, board)
    world = board.corners_m()
    homography, _ = cv2.findHomography(corners, world[:, :2], 0)
    if homography is None:
        raise CalibrationError("the board's corners are degenerate; cannot fit a homography")
    given = matrix is not None
    if matrix is not None:
        matrix = np.asarray(matrix, float)
        dist = np.zeros(5) if distortion is None else np.asarray(distortion, float).reshape(-1)
        ok, rvec, tvec = cv2.solvePnP(world, corners, matrix, dist, flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            raise CalibrationError("solvePnP failed to find the camera pose from the board")
    else:
        matrix, dist, rvec, tvec = _estimate_camera(corners, world, width, height)
    rotation, _ = cv2.Rodrigues(rvec)
    camera = PinholeCamera(width, height, matrix, dist, rotation, np.asarray(tvec).reshape(3))
    rms, worst = _errors_mm(camera.pixel_to_plane(corners, 0.0)[:, :2], world[:, :2])
    return Calibration(width, height, homography, camera, rms, worst, board, intrinsics_given=given)


def homography_errors_mm(calibration: Calibration, frame: np.ndarray) -> tuple[float, float]:
    """RMS and max error (mm) of the homography alone on the board seen in `frame`."""
    import cv2

    if calibration.board is None:
        raise CalibrationError("this calibration does not record its board")
    corners = find_board(frame, calibration.board)
    mapped = cv2.perspectiveTransform(corners.reshape(-1, 1, 2), calibration.homography)
    return _errors_mm(mapped.reshape(-1, 2), calibration.board.corners_m()[:, :2])
