"""`home`: move to the robot description's home pose by the fastest move."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Param, Status
from arborist.plugins.skill_support import MotionSkill


class Home(MotionSkill):
    """Move to the home pose of the robot description (or `pose_deg`), lifting first if low."""

    type_name = "home"
    failure_codes = ("unreachable",)
    pose_deg = Param(
        list[float], [], unit="deg", doc="joint angles; default: the description's home"
    )
    clearance_m = Param(float, 0.08, unit="m", minimum=0.0, maximum=0.4,
                        doc="height the tool rises to first if it is lower")  # fmt: skip

    def initialise(self) -> None:
        self.problem, self.problem_code = "", "config"
        if self.pose_deg:
            if len(self.pose_deg) != 3:
                self.problem = f"pose_deg: expected 3 joint angles, got {self.pose_deg}"
                return
            goal = np.radians(self.pose_deg)
        else:
            goal = np.asarray(self.context.description.home_rad, dtype=float)
        try:
            self.start_motion([*self.lift_from_here(self.clearance_m), goal])
        except ValueError as error:  # JointLimitError
            self.problem, self.problem_code = str(error), "unreachable"

    def update(self) -> Status:
        if self.problem:
            return self.fail(self.problem, code=self.problem_code)
        state = self.follow()
        if state.failed:
            return self.fail(state.reason, code="not_settled")
        return Status.SUCCESS if state.done else Status.RUNNING
