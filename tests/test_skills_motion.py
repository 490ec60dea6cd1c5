"""Following trajectories in the robot clock: the fastest moves, settling, and a stuck joint."""

from __future__ import annotations

import numpy as np
import pytest
from arborist.plugins.motion_exec import JointMotion, lift_waypoint, plan_waypoints
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist.drivers import connect
from arborist.kinematics import Arm
from arborist.motion import min_duration
from arborist.robot import RobotDescription

ROBOT = RobotDescription.default()
ARM = Arm.default()


def follow(robot, motion, period_s=0.01, limit_s=10.0):
    start = robot.now()
    while robot.now() - start < limit_s:
        state = motion.step(robot.now())
        if state.done or state.failed:
            return state, robot.now() - start
        robot.sleep(period_s)
    raise AssertionError("motion never ended")


@pytest.mark.parametrize("device", ["mock", "sim"])
def test_a_chain_of_moves_reaches_its_goal_at_the_planned_speed(device):
    from arborist.drivers.homing import connect_homed

    robot = connect_homed(device, seed=1)  # a simulated arm starts uncalibrated: home it
    waypoints = [np.radians([30.0, 20.0, 40.0]), np.radians([-20.0, 70.0, 10.0])]
    motion = JointMotion(robot, ROBOT, waypoints)
    start = robot.status().q
    planned = sum(
        min_duration(a, b, ROBOT.max_velocity_rad_s, ROBOT.max_accel_rad_s2, "trapezoid")
        for a, b in zip([start, waypoints[0]], waypoints, strict=True)
    )
    assert motion.duration_s == pytest.approx(planned)
    state, elapsed = follow(robot, motion)
    assert state.done, state.reason
    assert np.abs(robot.status().q - waypoints[-1]).max() <= 0.01
    assert elapsed < planned + 0.5
    robot.close()


def test_a_stuck_joint_fails_with_the_joint_named():
    robot = connect("mock", seed=1)
    robot.script_fault(0.0, "stuck_joint", joint=2)
    motion = JointMotion(robot, ROBOT, [np.radians([0.0, 45.0, 40.0])], settle_timeout_s=0.3)
    state, _ = follow(robot, motion)
    assert state.failed and "joint 'elbow'" in state.reason and "did not settle" in state.reason


def test_a_waypoint_outside_the_limits_is_refused_before_anything_moves():
    robot = connect("mock", seed=1)
    with pytest.raises(ValueError, match="elbow"):
        JointMotion(robot, ROBOT, [np.radians([0.0, 45.0, 170.0])])
    assert not [c for c in robot.commands if c.name == "move_joints"]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-1.2, 1.2)] * 3), min_size=1, max_size=4))
def test_planned_segments_join_the_waypoints_within_the_limits(points):
    start = np.zeros(3)
    waypoints = [np.array(p) for p in points]
    segments = plan_waypoints(start, waypoints, ROBOT, "trapezoid")
    for segment, a, b in zip(segments, [start, *waypoints[:-1]], waypoints, strict=True):
        assert np.allclose(segment.sample(0.0)[0], a) and np.allclose(
            segment.sample(segment.duration)[0], b
        )
        times = np.linspace(0.0, segment.duration, 50)
        _, qd, _ = segment.sample(times)
        assert (np.abs(qd) <= ROBOT.max_velocity_rad_s + 1e-6).all()


def test_lift_waypoint_goes_straight_up_or_not_at_all():
    q_low = ARM.ik(np.array([0.2, 0.05, 0.015]))
    lifted = lift_waypoint(ARM, q_low, 0.08)
    assert np.allclose(ARM.fk(lifted), [0.2, 0.05, 0.08], atol=1e-6)
    assert lift_waypoint(ARM, lifted, 0.05) is None
