"""The pinhole model: projecting then back-projecting onto the point's plane is the identity."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.vision import CalibrationError, PinholeCamera

CAMERA = PinholeCamera.look_at(
    (0.42, 0.0, 0.5), (0.19, 0.0, 0.0),
    fx_px=700, fy_px=700, cx_px=320, cy_px=240, width_px=640, height_px=480,
)  # fmt: skip
DISTORTED = PinholeCamera(
    640, 480, CAMERA.matrix, np.array([-0.1, 0.02, 0.001, -0.001, 0.0]),
    CAMERA.rotation, CAMERA.translation_m,
)  # fmt: skip


@given(st.floats(0.05, 0.35), st.floats(-0.2, 0.2), st.floats(0.0, 0.1), st.sampled_from([0, 1]))
def test_project_then_back_project_round_trips(x, y, z, distorted):
    camera = DISTORTED if distorted else CAMERA
    point = np.array([[x, y, z]])
    back = camera.pixel_to_plane(camera.project(point), z)
    assert back == pytest.approx(point, abs=1e-6)


def test_camera_frame_convention():
    assert CAMERA.position_m == pytest.approx([0.42, 0.0, 0.5])
    centre = CAMERA.project(np.array([[0.19, 0.0, 0.0]]))[0]
    assert centre == pytest.approx([320, 240])
    right = CAMERA.project(np.array([[0.19, 0.05, 0.0]]))[0]
    assert right[0] > 320  # looking back at the arm, +y is image right


def test_bad_cameras_are_rejected():
    with pytest.raises(CalibrationError, match="coincide"):
        PinholeCamera.look_at((0, 0, 1), (0, 0, 1), fx_px=1, fy_px=1, cx_px=0, cy_px=0,
                              width_px=10, height_px=10)  # fmt: skip
    with pytest.raises(CalibrationError, match="orthonormal"):
        PinholeCamera(640, 480, CAMERA.matrix, None, np.ones((3, 3)), np.zeros(3))
    with pytest.raises(CalibrationError, match="behind"):
        CAMERA.pixel_to_plane(np.array([[320.0, 0.0]]), 0.6)
