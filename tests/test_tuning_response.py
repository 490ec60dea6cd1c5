"""Step responses on the firmware simulator (and the mock): sane figures, nothing left changed."""

import itertools
import math

import arborist._firmware  # noqa: F401  (pip install -e builds it; a missing build fails)
import numpy as np
import pytest

from arborist.drivers import connect
from arborist.drivers.homing import connect_homed
from arborist.robot import Gains, RobotDescription
from arborist.tuning import StepTest, joint_index, run_step

STEP = math.radians(20.0)


@pytest.mark.parametrize("joint", [0, 1, 2])
@pytest.mark.parametrize("gravity_compensation", [True, False])
@pytest.mark.parametrize("payload_kg", [0.0, 0.2])
def test_default_gains_give_a_sane_step_response(joint, gravity_compensation, payload_kg):
    test = StepTest(joint, STEP, gravity_compensation=gravity_compensation, payload_kg=payload_kg)
    with connect_homed("sim", poll_ms=2) as robot:
        response = run_step(robot, test)
    m = response.metrics
    assert 0.02 < m.rise_time_s < 0.3  # torque-limited: faster than 20 deg in 20 ms is impossible
    assert m.overshoot_pct < 20.0
    assert m.settling_time_s is not None and m.settling_time_s < 0.5
    assert abs(m.steady_state_error_rad) < m.band_rad
    # The other joints hold their pose while one steps.
    others = [k for k in range(3) if k != joint]
    assert np.abs(response.q_rad[:, others] - response.start_rad[others]).max() < 0.03


def test_the_recording_is_in_robot_time_from_the_step():
    test = StepTest(1, -STEP, duration_s=0.5, sample_s=0.002)
    with connect_homed("sim", poll_ms=2) as robot:
        response = run_step(robot, test)
    assert response.t_s[0] == 0.0
    assert response.t_s[-1] == pytest.approx(0.5)
    assert np.allclose(np.diff(response.t_s), 0.002)
    assert response.q_rad.shape == (len(response.t_s), 3) == response.torque_nm.shape
    assert response.target_rad[1] == pytest.approx(response.start_rad[1] - STEP)
    assert response.device == "sim"


def test_low_damping_overshoots_more_than_the_defaults():
    with connect_homed("sim", poll_ms=2) as robot:
        soft = run_step(robot, StepTest(2, 0.1, gains=Gains(24.0, 0.0, 0.0))).metrics
        default = run_step(robot, StepTest(2, 0.1)).metrics
    assert soft.overshoot_pct > default.overshoot_pct + 10.0


def test_gains_options_and_payload_are_restored_afterwards():
    with connect_homed("sim", poll_ms=2) as robot:
        robot.plant.set_payload(0.05)
        before = (robot.kp.copy(), robot.ki.copy(), robot.kd.copy(), dict(robot.settings))
        test = StepTest(
            0, STEP, gains=Gains(10, 1, 0.5), gravity_compensation=False, payload_kg=0.3
        )
        run_step(robot, test)
        np.testing.assert_array_equal(robot.kp, before[0])
        np.testing.assert_array_equal(robot.kd, before[2])
        assert robot.settings == before[3]
        assert robot.plant.payload_kg == pytest.approx(0.05)


def test_only_the_stepped_joint_gets_the_gains_under_test():
    description = RobotDescription.default()
    with connect("mock", noise=False) as robot:
        run_step(robot, StepTest(1, STEP, gains=Gains(11.0, 12.0, 1.3), duration_s=0.1))
        first = next(c for c in robot.commands if c.name == "set_gains")
    defaults = [j.gains for j in description.joints]
    assert first.args["kp"] == (defaults[0].kp, 11.0, defaults[2].kp)
    assert first.args["kd"] == (defaults[0].kd, 1.3, defaults[2].kd)


def test_a_step_outside_the_limits_moves_nothing():
    with connect("mock") as robot:
        before = list(robot.commands)
        with pytest.raises(ValueError, match=r"joint 'base'.*outside its limits"):
            run_step(robot, StepTest(0, math.radians(120.0)))
        assert list(robot.commands) == before


@pytest.mark.parametrize(
    ("field", "value"),
    [("step_rad", 0.0), ("payload_kg", -1.0), ("duration_s", math.inf), ("sample_s", 5.0)],
)
def test_bad_step_tests_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        StepTest(**{"joint": 0, "step_rad": 0.1, field: value})
    with pytest.raises(ValueError, match=r"gains\.kd"):
        StepTest(0, 0.1, gains=Gains(1.0, 1.0, -1.0))


def test_joints_are_named_or_numbered():
    robot = RobotDescription.default()
    assert [joint_index(robot, j) for j in ("base", "shoulder", "elbow", 0, "2")] == [0, 1, 2, 0, 2]
    with pytest.raises(ValueError, match="unknown joint 'wrist'; expected one of base"):
        joint_index(robot, "wrist")
    with pytest.raises(ValueError, match="unknown joint"):
        joint_index(robot, 3)


def test_an_arm_away_from_the_start_pose_gets_there_smoothly():
    with connect_homed("sim", poll_ms=2) as robot:
        robot.move_joints([0.6, 1.2, 0.5])
        robot.sleep(1.5)
        robot.commands.clear()
        response = run_step(robot, StepTest(0, STEP, duration_s=0.5))
    setpoints = [np.array(c.args["q"]) for c in robot.commands if c.name == "move_joints"]
    assert len(setpoints) > 50  # a streamed trajectory, then the step
    jumps = [np.abs(b - a).max() for a, b in itertools.pairwise(setpoints[:-1])]  # [-1]: the step
    assert max(jumps) < 0.02  # rad per 2 ms sample: no jump towards the start pose
    assert np.abs(response.q_rad[0] - response.start_rad).max() < 0.01
    assert response.metrics.settled
