"""Following a joint trajectory in the robot's clock, one setpoint per tick, never blocking.

`JointMotion` chains rest-to-rest moves through joint-space waypoints, each the fastest the
robot's velocity and acceleration limits allow (trapezoidal profile by default), samples the
chain at the robot time of every tick (`step(now_s)`, sending `move_joints(q, qd)`), and after
the last sample holds the goal until the arm settles (every joint within `tolerance_rad` and
slower than `still_rad_s`, or within it for `dwell_s`), or reports that it did not within
`settle_timeout_s`.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from arborist.kinematics import Arm
from arborist.motion import Trajectory, fastest
from arborist.robot import RobotDescription

__all__ = ["JointMotion", "MotionState", "lift_waypoint", "plan_waypoints"]


@dataclass(frozen=True)
class MotionState:
    """The result of one step: `done`, `failed` (with `reason`) or neither (still moving)."""

    done: bool = False
    failed: bool = False
    reason: str = ""


RUNNING = MotionState()
DONE = MotionState(done=True)


def plan_waypoints(
    start_rad: np.ndarray, waypoints_rad: Sequence[np.ndarray], robot: RobotDescription, profile
) -> list[Trajectory]:
    """The fastest rest-to-rest segment between each consecutive pair (start first)."""
    points = [np.asarray(start_rad, dtype=float)] + [
        np.asarray(w, dtype=float) for w in waypoints_rad
    ]
    return [fastest(a, b, robot, profile) for a, b in itertools.pairwise(points)]


def lift_waypoint(arm: Arm, q_rad: np.ndarray, clearance_z_m: float) -> np.ndarray | None:
    """Joint angles with the tool straight above where it is now, at height `clearance_z_m` (m).

    None when the tool is already at least that high (no lift needed).
    """
    tool = np.asarray(arm.fk(q_rad), dtype=float).reshape(3)
    if tool[2] >= clearance_z_m - 1e-3:
        return None
    return np.asarray(arm.ik(np.array([tool[0], tool[1], clearance_z_m])), dtype=float)


class JointMotion:
    """A chain of fastest rest-to-rest joint moves, sampled in the robot clock.

    robot: a connected arborist Robot; waypoints_rad: the joint targets in order (rad).
    profile: "trapezoid" (the fastest the limits allow), "quintic" or "cubic".
    """

    def __init__(
        self,
        robot,
        description: RobotDescription,
        waypoints_rad: Sequence[np.ndarray],
        *,
        profile: str = "trapezoid",
        tolerance_rad: float = 0.01,
        still_rad_s: float = 0.1,
        settle_timeout_s: float = 1.0,
        dwell_s: float = 0.03,
    ) -> None:
        if not waypoints_rad:
            raise ValueError("JointMotion needs at least one waypoint")
        self.robot = robot
        self.description = description
        for q in waypoints_rad:
            robot.check_joints(q)  # JointLimitError names the joint before anything moves
        start = np.asarray(robot.status().q, dtype=float)
        self.segments = plan_waypoints(start, waypoints_rad, description, profile)
        self.ends_s = np.cumsum([s.duration for s in self.segments])
        self.goal_rad = np.asarray(waypoints_rad[-1], dtype=float)
        self.tolerance_rad = tolerance_rad
        self.still_rad_s = still_rad_s
        self.settle_timeout_s = settle_timeout_s
        self.dwell_s = dwell_s
        self.within_s: float | None = None
        self.start_s: float | None = None
        self.settled_s: float | None = None

    @property
    def duration_s(self) -> float:
        """The planned motion time (without settling), s."""
        return float(self.ends_s[-1])

    def joint_path(self, points_per_segment: int = 24) -> np.ndarray:
        """The planned joint angles (rad), shape (N, 3): each segment sampled evenly in time,
        for drawing the path (the live view's trajectory); nothing is sent."""
        if points_per_segment < 2:
            raise ValueError(f"points_per_segment must be >= 2, got {points_per_segment}")
        paths = [
            segment.sample(np.linspace(0.0, segment.duration, points_per_segment))[0]
            for segment in self.segments
        ]
        return np.concatenate(paths, axis=0)

    def _sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        index = int(np.searchsorted(self.ends_s, t, side="right"))
        index = min(index, len(self.segments) - 1)
        begin = 0.0 if index == 0 else float(self.ends_s[index - 1])
        q, qd, _ = self.segments[index].sample(t - begin)
        return q, qd

    def step(self, now_s: float) -> MotionState:
        """Send the setpoint for robot time `now_s` (s); report whether the motion has ended."""
        if self.start_s is None:
            self.start_s = now_s
        t = now_s - self.start_s
        if t < self.duration_s:
            q, qd = self._sample(t)
            self.robot.move_joints(
                np.clip(q, self.description.lower_rad, self.description.upper_rad), qd
            )
            return RUNNING
        if self.settled_s is None:
            self.robot.move_joints(self.goal_rad)
            self.settled_s = now_s  # first hold of the goal
        status = self.robot.status()
        error = np.abs(np.asarray(status.q) - self.goal_rad)
        if error.max() <= self.tolerance_rad:
            # The encoders' quantisation makes qd jump by a tick per sample, so "still" is either
            # a small qd or staying within tolerance for `dwell_s`.
            if self.within_s is None:
                self.within_s = now_s
            if np.abs(status.qd).max() <= self.still_rad_s or now_s - self.within_s >= self.dwell_s:
                return DONE
        else:
            self.within_s = None
        if now_s - self.settled_s > self.settle_timeout_s:
            joint = int(error.argmax())
            name = self.description.joints[joint].name
            return MotionState(
                failed=True,
                reason=(
                    f"the arm did not settle within {self.settle_timeout_s:g} s: joint '{name}' "
                    f"is {error[joint]:.4f} rad from its goal"
                ),
            )
        return RUNNING
