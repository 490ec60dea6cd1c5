"""Homing (arborist.drivers.homing) and the user's description copy, on the mock device.

The mock powers up uncalibrated like the simulator: in the calibration pose, its magnets at
random angles. tests/test_calibrate_cli.py runs the same commands on the simulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from arborist.drivers import NotCalibrated, connect
from arborist.drivers.description_file import (
    DescriptionFileError,
    flow,
    user_copy,
    write_fields,
)
from arborist.drivers.homing import CalibrationError, calibrate_arm, ensure_calibrated
from arborist.robot import builtin_robot_path, load_robot


def test_a_fresh_arm_reads_raw_ticks_and_calibrating_makes_its_pose_read_zero():
    with connect("mock", calibrated=False, seed=3) as robot:
        before = robot.status()
        assert not before.calibrated and np.abs(before.q).max() > 0.01
        result = calibrate_arm(robot)
        assert result.changed and result.stored
        np.testing.assert_allclose(robot.status().q, 0.0, atol=1e-9)
        assert robot.status().calibrated and not robot.status().enabled
        expected = np.mod(robot.units.rad_to_ticks(before.q), 4096)
        np.testing.assert_allclose(result.home_offset_ticks, expected, atol=1e-6)


def test_calibrating_twice_in_the_same_pose_changes_nothing():
    with connect("mock", calibrated=False, seed=4) as robot:
        first = calibrate_arm(robot)
        second = calibrate_arm(robot)
        assert not second.changed
        np.testing.assert_allclose(second.home_offset_ticks, first.home_offset_ticks)
        assert [c.name for c in robot.commands].count("calibrate") == 1


def test_a_calibrated_arm_far_from_the_pose_is_refused_unless_forced():
    with connect("mock") as robot:  # calibrated, at the mission home (shoulder 45 deg)
        with pytest.raises(CalibrationError, match=r"joint 1 'shoulder' is 45\.0 deg from"):
            calibrate_arm(robot)
        assert "calibrate" not in [c.name for c in robot.commands]
        result = calibrate_arm(robot, force=True)
        assert result.changed
        np.testing.assert_allclose(robot.status().q, 0.0, atol=1e-9)


def test_an_arm_moving_while_averaged_is_refused():
    with connect("mock") as robot:
        robot.move_joints([0.0, 0.0, 0.0])  # on its way: moving while the readings are taken
        with pytest.raises(CalibrationError, match=r"moved by .* ticks while its readings"):
            calibrate_arm(robot)


def test_runs_refuse_an_uncalibrated_real_board_and_home_a_simulated_one(monkeypatch):
    warnings = []
    with connect("mock", calibrated=False) as robot:
        assert ensure_calibrated(robot, warn=warnings.append) == "homed at power-up"
        assert robot.status().calibrated and "not calibrated" in warnings[0]
        assert ensure_calibrated(robot, warn=warnings.append) == "calibrated"
    with connect("mock", calibrated=False) as robot:
        monkeypatch.setattr(robot, "kind", "hid")
        with pytest.raises(NotCalibrated, match="arborist calibrate arm --device hid"):
            ensure_calibrated(robot)
        assert "calibrate" not in [c.name for c in robot.commands]  # nothing moved
        assert ensure_calibrated(robot, allow_uncalibrated=True, warn=warnings.append) == (
            "allowed uncalibrated"
        )


def test_the_description_copy_is_made_from_the_packaged_one_and_edited_in_place(tmp_path):
    path = user_copy(tmp_path / "arm.yaml")
    assert path.read_text() == builtin_robot_path().read_text()
    write_fields(path, {("calibration",): {"home_offset_ticks": [1.5, 2.0, 4095.0], "date": "x"}})
    loaded = load_robot(path)
    assert loaded.calibration.home_offset_ticks == (1.5, 2.0, 4095.0)
    text = path.read_text()
    assert "# A safe pose above the table" in text  # comments survive
    cell = {"offset_counts": 2000.5, "scale_nm_per_count": 0.006, "noise_counts": 2.0}
    write_fields(path, {("joints", 2, "load_cell"): cell}, {("joints", 2, "load_cell"): "a: b"})
    loaded = load_robot(path)
    assert loaded.joints[2].load_cell.offset_counts == 2000.5
    assert loaded.joints[1].load_cell == load_robot(builtin_robot_path()).joints[1].load_cell
    again = path.read_text()
    write_fields(path, {("joints", 2, "load_cell"): cell}, {("joints", 2, "load_cell"): "a: b"})
    assert path.read_text() == again  # writing the same values changes nothing


def test_description_copy_errors_are_clear(tmp_path):
    with pytest.raises(DescriptionFileError, match="packaged robot description"):
        user_copy(builtin_robot_path())
    with pytest.raises(DescriptionFileError, match="does not exist; run `arborist calibrate arm"):
        user_copy(tmp_path / "absent.yaml", create=False)
    with pytest.raises(DescriptionFileError, match=r"folder .* is missing"):
        user_copy(tmp_path / "no" / "arm.yaml")
    path = user_copy(tmp_path / "arm.yaml")
    before = path.read_text()
    with pytest.raises(DescriptionFileError, match="would not load"):
        write_fields(path, {("calibration",): {"home_offset_ticks": [1, 2, 9999], "date": "x"}})
    assert path.read_text() == before  # nothing written


def test_flow_writes_numbers_as_written():
    assert flow({"a": [0.1, 2, math.pi], "b": "2026-12-15"}) == (
        '{a: [0.1, 2, 3.1415926536], b: "2026-12-15"}'
    )
    with pytest.raises(DescriptionFileError):
        flow(math.nan)
