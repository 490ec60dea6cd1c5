"""Torques measured at a pose: move there, let the arm settle, average the load cells; and what
they say about a held object.

`PoseMeasurement` is the shared base of `tare` and `weigh` (seed 2.2.8): both must read the
torques at the same pose, with the arm still, averaged over a window of robot time.

The board has no jaw sensor (the robot description's `gripper.feedback: none`), so whether the
gripper holds something is judged by weighing: `held_mass_g` compares the torques now with a
reference taken empty, carried to the present pose through the kinematics (the links' gravity
model only moves it, so offsets and model errors cancel), and `min_held_mass_g` is the threshold
below which "nothing is held", from the load-cell calibration's noise floor.
"""

from __future__ import annotations

import math

import numpy as np
from arborist.behaviours import Param, Status
from arborist.plugins.skill_support import MotionSkill

from arborist.weighing import WeighingError, estimate_mass

DEFAULT_POSE_DEG = [0.0, 60.0, 30.0]
MIN_HELD_G = 12.0
"""Below this a held mass is not told from the joints' friction and hysteresis, g (the lightest
object of the worlds weighs 35 g)."""
NOISE_SIGMAS = 5.0
"""A held mass must stand this many noise sigmas above zero."""


def has_jaw_sensor(description) -> bool:
    """Whether the robot description declares a gripper opening sensor."""
    return description.gripper.feedback == "opening_sensor"


def held_mass_g(
    arm, q_rad: np.ndarray, torque_nm: np.ndarray, ref_q_rad: np.ndarray, ref_torque_nm: np.ndarray
) -> float:
    """The mass (g) at the tool that explains the torques at `q_rad`, against an empty reference
    (torques at `ref_q_rad`) moved to `q_rad` with the links' gravity model; NaN where the pose
    cannot weigh (a singularity)."""
    empty = (
        np.asarray(ref_torque_nm, dtype=float)
        + arm.gravity_torques(q_rad).reshape(3)
        - arm.gravity_torques(ref_q_rad).reshape(3)
    )
    try:
        return float(estimate_mass(arm, q_rad, torque_nm, empty).mass_g)
    except WeighingError:
        return math.nan


def min_held_mass_g(arm, description, q_rad: np.ndarray, replies: int, samples: int) -> float:
    """The held-mass threshold at `q_rad` (g): NOISE_SIGMAS times the weighing noise of a reading
    averaged over `replies` status replies (each of `samples` ADC samples), against a reference
    as long, from the load cells' noise_counts and scale; at least MIN_HELD_G."""
    jp = arm.jacobian(np.asarray(q_rad, dtype=float))[:3, :]
    row = np.linalg.pinv(jp.T)[2]
    sigma_nm = np.array(
        [j.load_cell.noise_counts * j.load_cell.scale_nm_per_count for j in description.joints]
    ) / math.sqrt(max(samples, 1) * max(replies, 1))
    sigma_g = math.sqrt(2.0 * float(np.sum((row * sigma_nm) ** 2))) / description.gravity_m_s2
    return max(MIN_HELD_G, NOISE_SIGMAS * sigma_g * 1000.0)


class TorqueAverage:
    """Load-cell torques (N·m) and joint angles (rad) averaged over a window of robot time."""

    def __init__(self, robot, start_s: float, window_s: float):
        self.robot = robot
        self.end_s = start_s + window_s
        self.torques: list[np.ndarray] = []
        self.angles: list[np.ndarray] = []

    def sample(self, now_s: float) -> bool:
        """Take one reading; True once the window is over (at least one reading taken)."""
        status = self.robot.status()
        self.torques.append(np.asarray(status.torque, dtype=float))
        self.angles.append(np.asarray(status.q, dtype=float))
        return now_s >= self.end_s

    @property
    def q_rad(self) -> np.ndarray:
        return np.mean(self.angles, axis=0)

    @property
    def torque_nm(self) -> np.ndarray:
        return np.mean(self.torques, axis=0)


class PoseMeasurement(MotionSkill):
    """Move to `pose_deg`, wait `settle_s`, then average status torques for `window_s`.

    Subclasses implement `measured(q_rad, torque_nm) -> Status` and may `check()` before the
    window (returning a failure Status to stop).
    """

    failure_codes = ("bad_pose",)
    pose_deg = Param(list[float], DEFAULT_POSE_DEG, unit="deg", doc="the weighing pose")
    settle_s = Param(float, 0.25, unit="s", minimum=0.0, maximum=5.0,
                     doc="wait after arriving, for the load cells to settle")  # fmt: skip
    window_s = Param(float, 0.3, unit="s", minimum=0.0, maximum=10.0,
                     doc="averaging window")  # fmt: skip
    clearance_m = Param(float, 0.08, unit="m", minimum=0.0, maximum=0.4,
                        doc="height the tool rises to first if it is lower")  # fmt: skip

    def initialise(self) -> None:
        self.problem = ""
        self.phase = "moving"
        self.samples: list[np.ndarray] = []
        self.angles: list[np.ndarray] = []
        if len(self.pose_deg) != 3:
            self.problem = f"pose_deg: expected 3 joint angles, got {self.pose_deg}"
            return
        self.pose_rad = np.radians(np.asarray(self.pose_deg, dtype=float))
        try:
            self.start_motion([*self.lift_from_here(self.clearance_m), self.pose_rad])
        except ValueError as error:  # JointLimitError
            self.problem = str(error)

    def check(self) -> Status | None:
        """Called once the arm is still, before averaging; a Status stops the node."""
        return None

    def measured(self, q_rad: np.ndarray, torque_nm: np.ndarray) -> Status:
        """Act on the averaged pose (rad) and load-cell torques (N·m); tare and weigh define it."""
        raise NotImplementedError(f"{type(self).__name__} must define measured()")

    def update(self) -> Status:
        if self.problem:
            return self.fail(self.problem, self._target(), code="bad_pose")
        now = self.context.now()
        if self.phase == "moving":
            state = self.follow()
            if state.failed:
                return self.fail(state.reason, self._target(), code="not_settled")
            if not state.done:
                return Status.RUNNING
            self.phase, self.window_start_s = "settling", now + self.settle_s
        if self.phase == "settling":
            if now < self.window_start_s:
                self.feedback_message = "settling"
                return Status.RUNNING
            stop = self.check()
            if stop is not None:
                return stop
            self.phase = "averaging"
        status = self.context.robot.status()
        self.samples.append(np.asarray(status.torque, dtype=float))
        self.angles.append(np.asarray(status.q, dtype=float))
        if now < self.window_start_s + self.window_s:
            self.feedback_message = f"averaging {len(self.samples)} load-cell readings"
            return Status.RUNNING
        return self.measured(np.mean(self.angles, axis=0), np.mean(self.samples, axis=0))

    def _target(self) -> dict | None:
        return self.target if "target" in self.declared_inputs else None
