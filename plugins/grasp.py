"""`grasp`: close the gripper on the target and verify the grasp by the jaw's opening."""

from __future__ import annotations

from arborist.behaviours import Input, Param, Status
from arborist.plugins.skill_support import Skill


class Grasp(Skill):
    """Close the gripper and verify: a jaw that closed fully (below `min_opening`) missed.

    On a miss the gripper opens again, so that a retry can approach afresh.
    """

    type_name = "grasp"
    resources = ("gripper",)
    failure_codes = ("grasp_missed",)
    min_opening = Param(
        float,
        0.1,
        minimum=0.0,
        maximum=1.0,
        doc="jaw opening (0 closed..1 open) below which nothing is held",
    )
    target = Input(dict, doc="the object being grasped")

    def initialise(self) -> None:
        self.context.robot.close_gripper()
        travel_s = self.context.description.gripper.travel_time_s
        self.until_s = self.context.now() + travel_s * 1.1 + 0.02

    def update(self) -> Status:
        if self.context.now() < self.until_s:
            self.feedback_message = "closing"
            return Status.RUNNING
        opening = self.jaw_opening()
        if opening < self.min_opening:
            self.context.robot.open_gripper()
            return self.fail(
                f"grasp missed: the jaw closed fully "
                f"(opening {opening:.2f} < {self.min_opening:g})",
                self.target,
                code="grasp_missed",
            )
        self.feedback_message = f"holding {self.target.get('id')} (jaw opening {opening:.2f})"
        return Status.SUCCESS
