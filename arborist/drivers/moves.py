"""Slow, supervised joint moves for the bring-up commands (calibration, checks, tuning).

Missions move with the planner of the skills; a bring-up command only needs to go to a pose at a
gentle pace and know that it got there: `move_to` streams a quintic move at a fraction of the
joint limits and waits until the arm is within a tolerance, or says which joint did not arrive.
"""

from __future__ import annotations

import math

import numpy as np

from arborist.drivers.base import Robot
from arborist.motion import min_duration, quintic

SETPOINT_PERIOD_S = 0.01
RUNAWAY_RAD = math.radians(10.0)
"""A joint this far from where it is sent is running away (a reversed motor or encoder)."""


class MoveError(RuntimeError):
    """The arm did not reach the pose (the message names the joint and how far off it is)."""


def move_to(
    robot: Robot,
    q_rad: np.ndarray,
    *,
    speed: float = 0.3,
    tolerance_rad: float = math.radians(1.0),
    settle_s: float = 1.5,
) -> np.ndarray:
    """Move to `q_rad` at `speed` (a fraction of the joint limits) and wait until every joint is
    within `tolerance_rad` (at most `settle_s` after the move's end). Returns the reached q."""
    target = robot.check_joints(q_rad)
    start = np.asarray(robot.status().q, dtype=float)
    description = robot.description
    duration = min_duration(
        start, target, description.max_velocity_rad_s * speed,
        description.max_accel_rad_s2 * speed, "quintic",
    )  # fmt: skip
    if duration > 0:
        path = quintic(start, target, duration)
        t0 = robot.now()
        while (t := robot.now() - t0) < duration:
            q, qd, _ = path.sample(t)
            robot.move_joints(q, qd)
            robot.sleep(SETPOINT_PERIOD_S)
            _check_runaway(robot, q)
    robot.move_joints(target)
    deadline = robot.now() + settle_s
    while True:
        q = np.asarray(robot.status().q, dtype=float)
        error = np.abs(q - target)
        if (error <= tolerance_rad).all():
            return q
        _check_runaway(robot, target)
        if robot.now() >= deadline:
            j = int(np.argmax(error))
            raise MoveError(
                f"joint {j} '{description.joints[j].name}' stopped {math.degrees(error[j]):.1f} "
                f"deg from {math.degrees(target[j]):.1f} deg (tolerance "
                f"{math.degrees(tolerance_rad):g} deg)"
            )
        robot.sleep(SETPOINT_PERIOD_S)


def _check_runaway(robot: Robot, sent: np.ndarray) -> None:
    """Stop every drive and raise MoveError if a joint is RUNAWAY_RAD from where it was sent."""
    error = np.abs(np.asarray(robot.status().q, dtype=float) - sent)
    j = int(np.argmax(error))
    if error[j] > RUNAWAY_RAD:
        robot.disable()
        raise MoveError(
            f"joint {j} '{robot.description.joints[j].name}' ran {math.degrees(error[j]):.0f} deg "
            "away from where it was sent and was stopped (a reversed motor or encoder? run "
            "`arborist device check`)"
        )
