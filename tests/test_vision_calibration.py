"""Calibration: board found at any pose, OpenCV 4.x and 5.x corner shapes, YAML round trip, CLI."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arborist.cli import main
from arborist.vision import (
    CalibrationError,
    Checkerboard,
    calibrate,
    load_calibration,
    normalise_corners,
    save_calibration,
)
from arborist.vision.calibration import homography_errors_mm
from arborist.world import WORLDS_DIR, SimCamera, default_camera_path, load_sim_camera, load_world


def _frame(board, seed=0):
    camera = load_sim_camera(default_camera_path(), seed=seed)
    world = load_world(WORLDS_DIR / "empty.yaml")
    world.checkerboard = board
    return SimCamera(world, *camera).render(), camera[0]


@pytest.mark.parametrize(
    "board",
    [
        Checkerboard(9, 6, 0.02, (0.24, -0.08), math.pi / 2),
        Checkerboard(9, 6, 0.02, (0.14, 0.08), -math.pi / 2),
        Checkerboard(7, 4, 0.02, (0.13, -0.07), 0.0),
        Checkerboard(7, 4, 0.02, (0.26, 0.05), math.pi),
        Checkerboard(7, 4, 0.018, (0.15, -0.08), 0.4),
    ],
)
def test_calibration_recovers_camera_at_any_board_pose(board):
    frame, truth = _frame(board)
    for matrix in (truth.matrix, None):
        result = calibrate(frame, board, matrix=matrix)
        assert result.rms_error_mm < 0.5
        # a small board constrains an estimated focal length poorly, but the table mapping holds
        tolerance_m = 0.005 if matrix is not None else 0.05
        assert np.linalg.norm(result.camera.position_m - truth.position_m) < tolerance_m
        assert homography_errors_mm(result, frame)[0] < 0.5
        points = np.array([[0.2, 0.05, 0.0], [0.15, -0.1, 0.015], [0.25, 0.1, 0.016]])
        mapped = result.to_table(truth.project(points), points[:, 2])
        assert np.abs(mapped - points[:, :2]).max() < 0.001


@pytest.mark.parametrize("shape", ["4.x", "5.x"])
def test_both_opencv_corner_shapes_give_the_same_result(monkeypatch, shape):
    board = Checkerboard(9, 6, 0.02, (0.24, -0.08), math.pi / 2)
    frame, truth = _frame(board)
    real = cv2.findChessboardCorners

    def reshaped(*args, **kwargs):
        found, corners = real(*args, **kwargs)
        corners = corners.reshape(-1, 1, 2) if shape == "4.x" else corners.reshape(-1, 2)
        return found, corners

    monkeypatch.setattr(cv2, "findChessboardCorners", reshaped)
    result = calibrate(frame, board, matrix=truth.matrix)
    assert result.rms_error_mm < 0.5


@given(st.integers(1, 60))
def test_normalise_corners_accepts_both_shapes(n):
    corners = np.arange(2 * n, dtype=np.float32).reshape(n, 2)
    assert np.array_equal(normalise_corners(corners.reshape(n, 1, 2)), corners)
    assert np.array_equal(normalise_corners(corners), corners)
    with pytest.raises(CalibrationError, match="shape"):
        normalise_corners(corners.reshape(1, n, 2) if n > 1 else np.zeros((2, 2, 2)))


def test_missing_board_is_a_clear_error():
    frame, _ = _frame(None)
    with pytest.raises(CalibrationError, match="no 9x6 checkerboard"):
        calibrate(frame, Checkerboard(9, 6, 0.02, (0.24, -0.08), math.pi / 2))


def test_symmetric_board_is_refused():
    with pytest.raises(CalibrationError, match="odd"):
        Checkerboard(8, 6, 0.02, (0.2, 0.0))


def test_calibration_yaml_round_trip(tmp_path):
    board = Checkerboard(9, 6, 0.02, (0.24, -0.08), math.pi / 2)
    frame, _ = _frame(board)
    result = calibrate(frame, board)
    save_calibration(result, tmp_path / "cal.yaml")
    loaded = load_calibration(tmp_path / "cal.yaml")
    pixels = np.array([[100.0, 200.0], [500.0, 300.0]])
    assert loaded.to_table(pixels, 0.015) == pytest.approx(result.to_table(pixels, 0.015), abs=1e-7)
    assert loaded.board == board and loaded.intrinsics_given is False


def test_bad_calibration_file_names_line_and_field(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("image_size_px: [640, 480]\nintrinsics:\n  fx_px: -3\n")
    with pytest.raises(CalibrationError, match=r"bad.yaml:3:\d+: intrinsics.fx_px: must be > 0"):
        load_calibration(path)


def test_shipped_calibration_maps_like_the_sim_camera():
    cal = load_calibration(default_camera_path().with_name("sim_calibration.yaml"))
    truth = load_sim_camera(default_camera_path())[0]
    point = np.array([[0.2, -0.05, 0.03]])
    assert cal.to_table(truth.project(point), 0.03) == pytest.approx(point[:, :2], abs=5e-4)


def test_cli_calibrates_the_sim_and_writes_yaml(tmp_path, capsys):
    out = tmp_path / "new-folder" / "cal.yaml"  # made
    assert main(["calibrate", "camera", "--source", "sim", "--output", str(out)]) == 0
    text = capsys.readouterr().out
    assert "reprojection error on the table: rms" in text and "mm" in text
    assert load_calibration(out).rms_error_mm < 0.5


def test_cli_reports_a_missing_board_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "cal.yaml"
    args = ["calibrate", "camera", "--board", "7x4", "--board-origin", "1.0,1.0", "-o", str(out)]
    assert main(args) == 1
    assert "no 7x4 checkerboard" in capsys.readouterr().err
    assert not out.exists()


def test_cli_statuses_say_whose_fault_and_nothing_is_written(tmp_path, capsys):
    out = tmp_path / "cal.yaml"
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera: [not, a, model\n")
    base = ["calibrate", "camera", "-o", str(out)]
    assert main([*base, "--intrinsics", str(bad)]) == 2  # a wrong file: invalid input
    assert str(bad) in capsys.readouterr().err
    for option, value in (("--seed", "-1"), ("--board-yaw-deg", "nan"), ("--board-origin", "0,inf"),
                          ("--square-mm", "0")):  # fmt: skip
        assert main([*base, option, value]) == 2  # was a bug report (seed) or "no board found"
        assert f"argument {option}:" in capsys.readouterr().err
    assert main([*base, "--source", str(tmp_path / "no-such-video.mp4")]) == 3  # the camera
    assert "arborist calibrate camera:" in capsys.readouterr().err
    assert main(["calibrate", "camera", "-o", str(tmp_path)]) == 2  # a folder: before the camera
    assert "is a folder, not a file" in capsys.readouterr().err
    assert not out.exists()


CALIBRATION_TEXT = default_camera_path().with_name("sim_calibration.yaml").read_text()


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, len(CALIBRATION_TEXT)), st.sampled_from(list("{}[]:,-#&*!\n 0x.\x01")))
def test_damaged_calibration_files_give_calibration_errors_only(tmp_path_factory, cut, char):
    path = tmp_path_factory.mktemp("cal") / "cal.yaml"
    path.write_text(CALIBRATION_TEXT[:cut] + char + CALIBRATION_TEXT[cut + 1 :])
    try:
        load_calibration(path)
    except CalibrationError as error:
        assert str(error).startswith(str(path)), str(error)
