"""The mock robot: the Robot API without firmware, recorded commands and scripted faults."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arborist.drivers import (
    DeviceDisconnected,
    DeviceRejected,
    DeviceTimeout,
    FieldError,
    JointLimitError,
    NotCalibrated,
    connect,
)
from arborist.kinematics import Arm
from arborist.robot import RobotDescription

ROBOT = RobotDescription.default()


def test_kinematic_moves_run_at_the_velocity_limit():
    with connect("mock") as robot:
        start = robot.status().q
        target = start + np.array([1.0, 0.2, -0.5])
        robot.move_joints(target)
        robot.sleep(0.25)
        moved = robot.status().q - start
        expected = np.clip(target - start, -ROBOT.max_velocity_rad_s * 0.25, None)
        np.testing.assert_allclose(moved, np.minimum(expected, ROBOT.max_velocity_rad_s * 0.25))
        robot.sleep(1.0)
        np.testing.assert_allclose(robot.status().q, target)
        assert robot.now() == pytest.approx(1.25)


def test_instant_moves_arrive_at_once():
    with connect("mock", motion="instant") as robot:
        robot.move_joints([0.1, 0.2, 0.3])
        np.testing.assert_allclose(robot.status().q, [0.1, 0.2, 0.3])
        assert robot.now() == 0.0


def test_every_command_is_recorded_with_its_time():
    with connect("mock") as robot:
        robot.move_joints([0.1, 0.2, 0.3])
        robot.sleep(0.5)
        robot.close_gripper()
        robot.set_gains(10.0, [1, 2, 3], 0.5)
        robot.configure(watchdog_ms=500)
        names = [(c.time_s, c.name) for c in robot.commands]
        assert names == [
            (0.0, "move_joints"),
            (0.5, "close_gripper"),
            (0.5, "set_gains"),
            (0.5, "configure"),
        ]
        _time_s, _name, args = robot.commands[0]
        assert args["q"] == (0.1, 0.2, 0.3)
        assert robot.commands[2].args["ki"] == (1.0, 2.0, 3.0)


def test_joint_limit_error_names_joint_value_and_limit_and_sends_nothing():
    with connect("mock") as robot:
        with pytest.raises(JointLimitError) as info:
            robot.move_joints([0.0, 3.0, 0.0])
        error = info.value
        assert error.joint == "shoulder" and error.index == 1
        assert error.upper_rad == pytest.approx(math.radians(135))
        assert "shoulder" in str(error) and "3.0000" in str(error) and "135.0" in str(error)
        with pytest.raises(JointLimitError, match="not a finite"):
            robot.move_joints([math.nan, 0.0, 0.0])
        assert list(robot.commands) == []


def test_gain_ranges_come_from_the_spec():
    with connect("mock") as robot:
        with pytest.raises(FieldError, match="kd"):
            robot.set_gains(1.0, 1.0, 1e6)
        with pytest.raises(FieldError, match="watchdog_ms"):
            robot.configure(watchdog_ms=1)
        assert list(robot.commands) == [] and robot.kd[0] == ROBOT.joints[0].gains.kd


def test_gripper_travels_in_robot_time_and_reports_only_its_command():
    with connect("mock") as robot:
        robot.close_gripper()
        robot.sleep(ROBOT.gripper.travel_time_s / 2)
        assert robot.plant.true_state()["gripper_opening"] == pytest.approx(0.5, abs=0.02)
        # Like the board (no jaw sensor), the reading is the command, not the jaw.
        assert robot.status().gripper_opening == robot.status().gripper_command == 0.0
        robot.sleep(ROBOT.gripper.travel_time_s)
        assert robot.plant.true_state()["gripper_opening"] == 0.0


def test_an_uncalibrated_mock_refuses_motion_until_calibrated():
    with connect("mock", calibrated=False) as robot:
        assert not robot.status().calibrated and not robot.status().enabled
        with pytest.raises(NotCalibrated, match="arborist calibrate arm"):
            robot.move_joints(ROBOT.home_rad)
        assert robot.stop()  # holding an uncalibrated arm means drives at stop
        robot.calibrate()
        status = robot.status()
        assert status.calibrated and not status.enabled  # at stop until the next move
        np.testing.assert_allclose(status.q, 0.0, atol=1e-9)
        robot.move_joints([0.1, 0.2, 0.3])
        robot.sleep(1.0)
        np.testing.assert_allclose(robot.status().q, [0.1, 0.2, 0.3], atol=1e-6)


def test_torque_is_gravity_plus_payload():
    arm = Arm(ROBOT)
    with connect("mock", noise=False) as robot:
        q = robot.status().q
        robot.plant.set_payload(0.2)
        np.testing.assert_allclose(robot.status().torque, arm.gravity_torques(q, 0.2).ravel())
        with pytest.raises(ValueError, match="payload"):
            robot.plant.set_payload(-1.0)


def test_noise_is_seeded():
    a = connect("mock", seed=3).status().torque
    b = connect("mock", seed=3).status().torque
    c = connect("mock", seed=4).status().torque
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_calibrate_makes_the_present_pose_read_zero():
    with connect("mock") as robot:
        robot.move_joints([0.3, 0.4, 0.5])
        robot.sleep(1.0)
        offsets = robot.calibrate()
        np.testing.assert_allclose(robot.status().q, 0.0, atol=1e-12)
        np.testing.assert_allclose(offsets, np.array([0.3, 0.4, 0.5]) / ROBOT.rad_per_tick)
        robot.sleep(0.5)
        np.testing.assert_allclose(robot.status().q, 0.0, atol=1e-12)  # held, no jump


def test_scripted_unplug_fires_mid_sleep_at_its_time():
    robot = connect("mock")
    robot.script_fault(at_s=0.7, kind="unplug")
    robot.sleep(0.5)
    with pytest.raises(DeviceDisconnected, match=r"0\.700"):
        robot.sleep(1.0)
    assert robot.now() == pytest.approx(0.7)
    with pytest.raises(DeviceDisconnected):
        robot.move_joints([0.0, 0.5, 0.0])
    assert robot.stop() is False and isinstance(robot.last_error, DeviceDisconnected)


def test_scripted_timeout_fires_once():
    robot = connect("mock")
    robot.script_fault(at_s=0.0, kind="timeout")
    with pytest.raises(DeviceTimeout):
        robot.status()
    robot.status()


def test_stuck_joint_stops_only_that_joint():
    robot = connect("mock")
    robot.script_fault(at_s=0.0, kind="stuck_joint", joint=2)
    start = robot.status().q
    robot.move_joints(start + 0.3)
    robot.sleep(1.0)
    moved = robot.status().q - start
    np.testing.assert_allclose(moved, [0.3, 0.3, 0.0])


def test_reject_and_watchdog_faults():
    robot = connect("mock")
    robot.script_fault(at_s=0.1, kind="reject", reason="out_of_limits")
    robot.script_fault(at_s=0.2, kind="watchdog_hold")
    robot.move_joints([0.0, 0.5, 0.0])
    robot.sleep(0.1)
    with pytest.raises(DeviceRejected) as info:
        robot.move_joints([0.0, 0.6, 0.0])
    assert info.value.server == "setpoint" and info.value.reason == "out_of_limits"
    robot.sleep(0.15)
    held = robot.status()
    assert held.watchdog_hold
    robot.sleep(0.2)
    np.testing.assert_allclose(robot.status().q, held.q)
    robot.move_joints([0.0, 0.6, 0.0])
    assert not robot.status().watchdog_hold


def test_bad_fault_scripts_are_refused():
    robot = connect("mock")
    with pytest.raises(ValueError, match="unknown fault kind"):
        robot.script_fault(1.0, "meteor")
    with pytest.raises(ValueError, match="joint="):
        robot.script_fault(1.0, "stuck_joint")
    with pytest.raises(ValueError, match="reason"):
        robot.script_fault(1.0, "reject", reason="because")


def test_context_manager_stops_on_error():
    with pytest.raises(RuntimeError), connect("mock") as robot:
        robot.move_joints([0.5, 0.5, 0.5])
        robot.sleep(0.1)
        raise RuntimeError("skill failed")
    assert robot.commands[-1].name == "stop"
    with pytest.raises(DeviceDisconnected, match="closed"):
        robot.status()


def test_connect_refuses_unknown_kinds_and_options():
    with pytest.raises(ValueError, match="sim, mock, hid"):
        connect("usb")
    with pytest.raises(TypeError, match="warp"):
        connect("mock", warp=9)


def test_status_flags_by_name():
    with connect("mock") as robot:
        status = robot.status()
        assert status.flag("gravity_compensation") and not status.flag("watchdog_hold")
        assert status.flag_names == ("gravity_compensation", "calibrated")
        with pytest.raises(KeyError, match="drive_saturated"):
            status.flag("sleepy")
