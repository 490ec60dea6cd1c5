"""The pinhole camera: intrinsics, pose in the robot (world) frame, projection, back-projection.

World frame = robot base frame, z up, the table is the plane z = 0. Camera frame follows OpenCV:
x right, y down, z forward. `rotation` and `translation_m` map world points into the camera frame:
p_cam = R @ p_world + t. Both the simulated camera (which renders through it) and the pixel->table
mapping (which inverts it at a known height) use this one model.
"""

from __future__ import annotations

import msgspec
import numpy as np  # OpenCV is imported where it is used: loading this module must stay cheap
from msgspec.structs import force_setattr

from arborist.vision.errors import CalibrationError


def _vec(value: object, n: int, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float).reshape(-1)
    if array.shape != (n,) or not np.all(np.isfinite(array)):
        raise CalibrationError(f"{name}: expected {n} finite numbers, got {value!r}")
    return array


class PinholeCamera(msgspec.Struct, frozen=True):
    """A calibrated camera: K (px), distortion (OpenCV k1 k2 p1 p2 k3), pose world->camera (m)."""

    width_px: int
    height_px: int
    matrix: np.ndarray
    distortion: np.ndarray
    rotation: np.ndarray
    translation_m: np.ndarray

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise CalibrationError(
                f"image size must be positive, got {self.width_px}x{self.height_px}"
            )
        matrix = np.asarray(self.matrix, dtype=float)
        rotation = np.asarray(self.rotation, dtype=float)
        if matrix.shape != (3, 3) or matrix[0, 0] <= 0 or matrix[1, 1] <= 0:
            raise CalibrationError(f"camera matrix must be 3x3 with fx, fy > 0, got {matrix!r}")
        if rotation.shape != (3, 3) or not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6):
            raise CalibrationError(f"rotation must be a 3x3 orthonormal matrix, got {rotation!r}")
        force_setattr(self, "matrix", matrix)
        force_setattr(self, "rotation", rotation)
        force_setattr(self, "translation_m", _vec(self.translation_m, 3, "translation_m"))
        dist = np.zeros(5) if self.distortion is None else np.asarray(self.distortion, float)
        force_setattr(self, "distortion", dist.reshape(-1))

    @classmethod
    def look_at(
        cls,
        position_m: object,
        target_m: object,
        *,
        fx_px: float,
        fy_px: float,
        cx_px: float,
        cy_px: float,
        width_px: int,
        height_px: int,
        distortion: object = None,
        up: object = (0.0, 0.0, 1.0),
    ) -> PinholeCamera:
        """A camera at `position_m` looking at `target_m` (world frame, m), image top to `up`."""
        position = _vec(position_m, 3, "position_m")
        forward = _vec(target_m, 3, "look_at_m") - position
        if np.linalg.norm(forward) < 1e-9:
            raise CalibrationError("camera position and look-at target coincide")
        z_axis = forward / np.linalg.norm(forward)
        x_axis = np.cross(z_axis, _vec(up, 3, "up"))
        if np.linalg.norm(x_axis) < 1e-9:
            raise CalibrationError("camera looks along its 'up' vector; choose another up")
        x_axis /= np.linalg.norm(x_axis)
        y_axis = np.cross(z_axis, x_axis)
        rotation = np.vstack([x_axis, y_axis, z_axis])
        matrix = np.array([[fx_px, 0.0, cx_px], [0.0, fy_px, cy_px], [0.0, 0.0, 1.0]])
        dist = np.zeros(5) if distortion is None else np.asarray(distortion, float)
        return cls(width_px, height_px, matrix, dist, rotation, -rotation @ position)

    @property
    def position_m(self) -> np.ndarray:
        """The camera centre in the world frame, m."""
        return -self.rotation.T @ self.translation_m

    @property
    def has_distortion(self) -> bool:
        """Whether any lens distortion coefficient is non-zero."""
        return bool(np.any(self.distortion != 0.0))

    def to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """World points (N, 3) m -> camera-frame points (N, 3) m."""
        return np.asarray(points_m, float).reshape(-1, 3) @ self.rotation.T + self.translation_m

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """World points (N, 3) m -> pixels (N, 2); points must lie in front of the camera."""
        import cv2

        points = np.asarray(points_m, float).reshape(-1, 3)
        if self.has_distortion:
            rvec, _ = cv2.Rodrigues(self.rotation)
            pixels, _ = cv2.projectPoints(
                points, rvec, self.translation_m, self.matrix, self.distortion
            )
            return pixels.reshape(-1, 2)
        cam = self.to_camera(points)
        k = self.matrix
        z = cam[:, 2]
        u = k[0, 0] * cam[:, 0] / z + k[0, 1] * cam[:, 1] / z + k[0, 2]
        v = k[1, 1] * cam[:, 1] / z + k[1, 2]
        return np.column_stack([u, v])

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) -> unit ray directions (N, 3) in the world frame, from `position_m`."""
        import cv2

        px = np.asarray(pixels, float).reshape(-1, 2)
        if self.has_distortion:
            norm = cv2.undistortPoints(px.reshape(-1, 1, 2), self.matrix, self.distortion)
            norm = norm.reshape(-1, 2)
        else:
            k = self.matrix
            y = (px[:, 1] - k[1, 2]) / k[1, 1]
            x = (px[:, 0] - k[0, 2] - k[0, 1] * y) / k[0, 0]
            norm = np.column_stack([x, y])
        directions = np.column_stack([norm, np.ones(len(norm))]) @ self.rotation
        return directions / np.linalg.norm(directions, axis=1, keepdims=True)

    def pixel_to_plane(self, pixels: np.ndarray, z_m: float | np.ndarray = 0.0) -> np.ndarray:
        """Intersect the rays of pixels (N, 2) with the horizontal plane(s) z = z_m; -> (N, 3) m.

        Pass an object's top-face height as z_m to locate it with perspective taken into account.
        """
        directions = self.rays(pixels)
        origin = self.position_m
        z = np.broadcast_to(np.asarray(z_m, float), (len(directions),))
        dz = directions[:, 2]
        if np.any(np.abs(dz) < 1e-9):
            raise CalibrationError("a pixel's ray is parallel to the table plane")
        scale = (z - origin[2]) / dz
        if np.any(scale <= 0):
            raise CalibrationError("a pixel's ray meets the plane behind the camera")
        return origin + directions * scale[:, None]
