"""`calibrate`: home the arm inside a mission, for cells that home at start (issue #19).

The arm must stand in the calibration pose (DH zero: upper arm horizontal, forearm straight
down), as a real arm does when it is powered up there. The node does what `arborist calibrate
arm` does (arborist.drivers.homing), tick by tick: it averages the readings over `average_s`,
refuses a moving arm, sends the calibration (stored in the board's flash unless `store` is off)
and checks that the pose now reads zero. An arm that is already calibrated is left as it is.
"""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Param, Status
from arborist.plugins.skill_support import Skill


def _homing():
    """arborist.drivers.homing, imported when a calibration runs: loading the plugin (for
    `arborist validate`, say) does not pay for the driver stack (~20 ms)."""
    from arborist.drivers import homing

    return homing


class Calibrate(Skill):
    """Home an uncalibrated arm at the calibration pose; SUCCESS at once if it is calibrated."""

    type_name = "calibrate"
    resources = ("arm",)
    failure_codes = ("calibration_failed",)
    average_s = Param(float, 0.5, unit="s", minimum=0.05, maximum=10.0,
                      doc="how long the readings are averaged, before and after")  # fmt: skip
    store = Param(bool, True, doc="also store the home offsets in the board's flash")

    def initialise(self) -> None:
        self.phase = "averaging"
        self.samples: list[np.ndarray] = []
        self.until_s = self.context.now() + self.average_s
        self.problem = ""
        robot = self.context.robot
        if robot.status().calibrated:
            self.phase = "done"
            return
        homing = _homing()
        try:
            homing.check_encoders(robot)
        except homing.CalibrationError as error:
            self.problem = str(error)

    def update(self) -> Status:
        if self.problem:
            return self.fail(f"calibration failed: {self.problem}", code="calibration_failed")
        if self.phase == "done":
            self.feedback_message = "the arm is calibrated"
            return Status.SUCCESS
        robot = self.context.robot
        self.samples.append(np.asarray(robot.status().q, dtype=float))
        if self.context.now() < self.until_s:
            self.feedback_message = f"{self.phase} the joint readings"
            return Status.RUNNING
        stack = np.array(self.samples)
        self.samples = []
        self.until_s = self.context.now() + self.average_s
        homing = _homing()
        try:
            if self.phase == "averaging":
                homing.check_still(robot, robot.units.rad_to_ticks(np.ptp(stack, axis=0)))
                robot.calibrate(store=self.store, measured_rad=stack.mean(axis=0))
                self.phase = "checking"
                return Status.RUNNING
            homing.check_zero(stack.mean(axis=0))
        except homing.CalibrationError as error:
            return self.fail(f"calibration failed: {error}", code="calibration_failed")
        self.context.log(f"calibrated the arm (serial {robot.serial}) at the calibration pose")
        self.feedback_message = "calibrated"
        return Status.SUCCESS
