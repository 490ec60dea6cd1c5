"""`approach`: inverse kinematics, then the fastest moves above the target and down to it."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Input, Param, Status
from arborist.plugins.skill_support import MotionSkill, grasp_point

from arborist.kinematics import UnreachableError


class Approach(MotionSkill):
    """Open the gripper, move `hover_m` above the target's grasp point, then down onto it.

    Fails, before anything moves, when the target is out of reach (with the reason from the
    kinematics: which joint limit, or how far out of the workspace).
    """

    type_name = "approach"
    resources = ("arm", "gripper")
    failure_codes = ("unreachable",)
    hover_m = Param(float, 0.05, unit="m", minimum=0.0, maximum=0.2, doc="clearance above it")
    elbow = Param(str, "up", choices=("up", "down"), doc="elbow branch of the IK")
    target = Input(dict, doc="the object to approach")

    def initialise(self) -> None:
        self.problem = ""
        target = self.target
        point = grasp_point(target, f"node '{self.name}'")
        above = point + np.array([0.0, 0.0, self.hover_m])
        try:
            q_above, q_at = self.ik(above, self.elbow), self.ik(point, self.elbow)
        except UnreachableError as error:
            self.problem = f"unreachable: {error}"
            return
        self.context.robot.open_gripper()
        self.start_motion([*self.lift_from_here(float(above[2])), q_above, q_at])

    def update(self) -> Status:
        if self.problem:
            return self.fail(self.problem, self.target, code="unreachable")
        state = self.follow()
        if state.failed:
            return self.fail(state.reason, self.target, code="not_settled")
        if state.done:
            self.feedback_message = f"at {self.target.get('id')}"
            return Status.SUCCESS
        self.feedback_message = f"approaching {self.target.get('id')}"
        return Status.RUNNING
