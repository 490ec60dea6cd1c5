"""Torques measured at a pose: move there, let the arm settle, average the load cells.

`PoseMeasurement` is the shared base of `tare` and `weigh` (seed 2.2.8): both must read the
torques at the same pose, with the arm still, averaged over a window of robot time.
"""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Param, Status
from arborist.plugins.skill_support import MotionSkill

DEFAULT_POSE_DEG = [0.0, 60.0, 30.0]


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
