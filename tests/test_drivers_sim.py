"""The sim device: the real firmware core (arborist._firmware) and plant, in simulated time.

A simulated arm powers up uncalibrated in the calibration pose (DH zero), like a real one; the
tests home it there first (`homed`), as `arborist calibrate arm` does.
"""

from __future__ import annotations

import time

import arborist._firmware  # noqa: F401  (pip install -e builds it; a missing build fails)
import numpy as np
import pytest

from arborist.drivers import (
    DeviceRejected,
    FeedForwardError,
    NotCalibrated,
    TelemetryRecorder,
    connect,
)
from arborist.drivers.homing import calibrate_arm
from arborist.drivers.state import sim_flash_path
from arborist.kinematics import Arm
from arborist.robot import RobotDescription

ROBOT = RobotDescription.default()
TARGET = np.array([0.3, 0.9, 0.4])


def homed(**options):
    """A simulated arm (fresh: its flash not kept) homed at its power-up pose."""
    robot = connect("sim", persist=False, **options)
    calibrate_arm(robot, store=False)
    return robot


def test_a_fresh_simulated_arm_is_uncalibrated_and_its_drives_stay_at_stop():
    with connect("sim", persist=False) as robot:
        status = robot.status()
        assert not status.calibrated and not status.enabled
        assert robot.serial.startswith("SIM-")
        with pytest.raises(NotCalibrated, match="arborist calibrate arm"):
            robot.move_joints(ROBOT.home_rad)
        # The board refuses by itself what the host check refuses.
        report = robot._setpoint_report(np.zeros(3), np.zeros(3))
        with pytest.raises(DeviceRejected) as info:
            robot.codec.decode_reply(robot.link.request(report))
        assert info.value.reason == "not_calibrated"
        robot.sleep(0.5)
        assert not robot.status().enabled


def test_a_calibration_stored_in_flash_outlives_the_connection(tmp_path, monkeypatch):
    monkeypatch.setenv("ARBORIST_STATE_DIR", str(tmp_path))
    with connect("sim", arm_seed=5) as robot:
        assert not robot.status().calibrated
        result = calibrate_arm(robot)
        assert result.stored and robot.status().calibrated
        serial = robot.serial
    assert sim_flash_path(serial).is_file()
    with connect("sim", arm_seed=5, seed=3) as robot:  # the same arm, another run
        assert robot.status().calibrated
        np.testing.assert_allclose(robot.status().q, 0.0, atol=0.01)
    with connect("sim", arm_seed=6) as robot:  # another arm
        assert not robot.status().calibrated and robot.serial != serial


def test_a_velocity_feed_forward_beyond_the_joint_bound_is_refused_before_sending():
    with homed() as robot:
        sent = robot.link.exchanges
        with pytest.raises(FeedForwardError, match=r"joint 1 'shoulder'.*2\.5000 rad/s"):
            robot.move_joints(np.zeros(3), [0.0, 2.5, 0.0])
        assert robot.link.exchanges == sent
        report = robot._setpoint_report(np.zeros(3), np.array([0.0, 2.5, 0.0]))
        with pytest.raises(DeviceRejected) as info:  # and the board refuses it too
            robot.codec.decode_reply(robot.link.request(report))
        assert (info.value.reason, info.value.field) == ("out_of_range", "velocity[1]")


def test_the_payload_goes_to_the_firmware():
    with homed() as robot:
        robot.set_payload(0.2)
        assert robot.settings["payload_kg"] == 0.2
        assert robot.commands[-1].name == "set_payload"
        robot.configure(watchdog_ms=300)  # other options leave the payload as it is
        assert robot.settings["payload_kg"] == 0.2 and robot.settings["watchdog_ms"] == 300


def test_moves_to_a_setpoint_and_settles_in_simulated_time():
    with homed(seed=0) as robot:
        assert robot.kind == "sim" and robot.plant is not None
        robot.move_joints(TARGET)
        started, t0 = time.monotonic(), robot.now()
        robot.sleep(3.0)
        wall = time.monotonic() - started
        assert robot.now() - t0 == pytest.approx(3.0, abs=0.01)
        assert wall < 3.0, f"3 s of simulated time took {wall:.2f} s"
        window = []
        for _ in range(40):  # settled: stays within tolerance over the next 0.2 s
            robot.sleep(0.005)
            window.append(robot.status())
        q = np.array([s.q for s in window])
        np.testing.assert_allclose(q, np.broadcast_to(TARGET, q.shape), atol=0.02)
        assert np.abs(np.mean([s.qd for s in window], axis=0)).max() < 0.1
        assert not any(s.watchdog_hold for s in window)
        true = robot.plant.true_state()
        np.testing.assert_allclose(true["q_rad"], window[-1].q, atol=0.01)
        assert np.abs(true["qd_rad_s"]).max() < 0.3


def test_a_seed_makes_runs_repeat():
    runs = []
    for _ in range(2):
        recorder = TelemetryRecorder()
        with homed(seed=7, telemetry=recorder) as robot:
            robot.move_joints(TARGET)
            robot.sleep(0.3)
        runs.append(recorder.telemetry())
    np.testing.assert_array_equal(runs[0].q_rad, runs[1].q_rad)
    np.testing.assert_array_equal(runs[0].torque_nm, runs[1].torque_nm)


def test_polling_in_sleep_keeps_the_watchdog_fed_and_silence_trips_it():
    with homed() as robot:
        robot.configure(watchdog_ms=50)
        robot.sleep(0.5)
        assert not robot.status().watchdog_hold
        robot.link.transport.step(200)  # 200 ms with no report from the host
        assert robot.status().watchdog_hold
        robot.move_joints(robot.status().q)
        assert not robot.status().watchdog_hold


def test_the_firmware_rejects_what_the_host_check_would_have_caught():
    with homed() as robot:
        beyond = ROBOT.joints[1].upper_rad + 0.2
        report = robot._setpoint_report(np.array([0.0, beyond, 0.0]), np.zeros(3))
        with pytest.raises(DeviceRejected) as info:
            robot.codec.decode_reply(robot.link.request(report))
        assert (info.value.reason, info.value.field) == ("out_of_limits", "position[1]")


def test_payload_torque_matches_the_kinematics_model():
    arm = Arm(ROBOT)
    with homed(seed=1) as robot:
        robot.move_joints(TARGET)
        robot.sleep(2.0)
        empty = robot.status()
        robot.plant.set_payload(0.2)
        robot.sleep(1.0)
        loaded = robot.status()
        expected = (arm.gravity_torques(loaded.q, 0.2) - arm.gravity_torques(loaded.q, 0.0)).ravel()
        measured = loaded.torque - empty.torque
        np.testing.assert_allclose(measured[1:], expected[1:], rtol=0.15, atol=0.02)


def test_calibrate_zeroes_the_present_pose():
    with homed() as robot:
        robot.move_joints(TARGET)
        robot.sleep(2.0)
        robot.calibrate()
        np.testing.assert_allclose(robot.status().q, 0.0, atol=2 * ROBOT.rad_per_tick)
        robot.sleep(0.5)
        np.testing.assert_allclose(robot.status().q, 0.0, atol=0.01)


def test_gripper_closes_over_its_travel_time_and_reports_only_its_command():
    with connect("sim", persist=False) as robot:
        robot.close_gripper()
        robot.sleep(ROBOT.gripper.travel_time_s / 2)
        assert robot.status().gripper_opening == robot.status().gripper_command == 0.0
        assert 0.1 < robot.plant.true_state()["gripper_opening"] < 0.9  # the jaw: not sensed
        robot.sleep(ROBOT.gripper.travel_time_s)
        assert robot.plant.true_state()["gripper_opening"] < 0.05
        robot.open_gripper()
        robot.sleep(ROBOT.gripper.travel_time_s + 0.2)
        assert robot.status().gripper_command == 1.0
        assert robot.plant.true_state()["gripper_opening"] > 0.95


def test_realtime_follows_the_wall_clock():
    with connect("sim", realtime=True, persist=False) as robot:
        robot.calibrate(store=False)
        robot.move_joints(TARGET)
        robot.sleep(0.3)
        firmware_s = robot.plant.true_state()["time_s"]
        assert robot.now() == pytest.approx(0.3, abs=0.1)
        assert firmware_s == pytest.approx(robot.now(), abs=0.1)
