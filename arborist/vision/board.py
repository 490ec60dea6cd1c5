"""The calibration checkerboard: its size and its pose on the table in the robot frame."""

from __future__ import annotations

import math

import msgspec
import numpy as np

from arborist.vision.errors import CalibrationError


class Checkerboard(msgspec.Struct, frozen=True):
    """A printed checkerboard lying on the table, for camera calibration.

    `columns` x `rows` are inner corners; the first inner corner is at `origin_m` (x, y), the rows
    run along the board's x axis, which is turned `yaw_rad` from the world x axis. The outer square
    diagonal from the first corner is black; columns + rows must be odd so the board has no 180 deg
    symmetry and its corners' order is unambiguous.
    """

    columns: int
    rows: int
    square_m: float
    origin_m: tuple[float, float]
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.columns < 3 or self.rows < 3:
            raise CalibrationError(
                f"checkerboard needs >= 3x3 inner corners, got {self.columns}x{self.rows}"
            )
        if (self.columns + self.rows) % 2 == 0:
            raise CalibrationError(
                f"checkerboard {self.columns}x{self.rows}: columns + rows must be odd "
                "(an even sum makes the board symmetric under a half turn)"
            )
        if not self.square_m > 0:
            raise CalibrationError(f"checkerboard square must be > 0 m, got {self.square_m}")

    def to_world(self, board_xy: np.ndarray) -> np.ndarray:
        """Board-frame points (N, 2) m -> world table points (N, 3) m at z = 0."""
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        xy = np.asarray(board_xy, float).reshape(-1, 2)
        world = xy @ np.array([[c, s], [-s, c]]) + np.asarray(self.origin_m, float)
        return np.column_stack([world, np.zeros(len(world))])

    def corners_m(self) -> np.ndarray:
        """Inner corners in world coordinates (N, 3), row by row, as OpenCV orders them."""
        r, c = np.mgrid[0 : self.rows, 0 : self.columns]
        board = np.column_stack([c.ravel(), r.ravel()]) * self.square_m
        return self.to_world(board)
