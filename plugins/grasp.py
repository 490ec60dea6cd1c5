"""`grasp`: close the gripper on the target and verify the grasp by what the arm can sense."""

from __future__ import annotations

import math

import numpy as np
from arborist.behaviours import Input, Param, Status
from arborist.plugins.load_cell import TorqueAverage, has_jaw_sensor, held_mass_g, min_held_mass_g
from arborist.plugins.skill_support import MotionSkill, object_id

from arborist.kinematics import UnreachableError


class Grasp(MotionSkill):
    """Close the gripper and verify that something is held.

    The real board has no jaw sensor (`gripper.feedback: none`): the grasp reads the load cells
    empty at the object, closes, lifts `lift_m` and weighs; a held mass below the threshold (the
    load-cell noise floor, at least `min_mass_g`) is a miss, and the camera, when the mission has
    one, tells whether the object is still at its spot. With a declared opening sensor a jaw that
    closed fully (below `min_opening`) is a miss. On a miss the gripper opens again, so that a
    retry can approach afresh. A held object's estimated mass goes to the firmware's payload.
    """

    type_name = "grasp"
    resources = ("arm", "gripper")
    failure_codes = ("grasp_missed",)
    min_opening = Param(float, 0.1, minimum=0.0, maximum=1.0,
                        doc="with a jaw sensor: opening below which nothing is held")  # fmt: skip
    min_mass_g = Param(float, 12.0, unit="g", minimum=0.0, maximum=1000.0,
                       doc="without one: the least held mass that counts as a grasp")  # fmt: skip
    lift_m = Param(float, 0.015, unit="m", minimum=0.005, maximum=0.05,
                   doc="how far the grasp lifts to weigh")  # fmt: skip
    window_s = Param(float, 0.1, unit="s", minimum=0.01, maximum=2.0,
                     doc="load-cell averaging window, empty and lifted")  # fmt: skip
    settle_s = Param(float, 0.1, unit="s", minimum=0.0, maximum=2.0,
                     doc="wait after the lift before weighing")  # fmt: skip
    target = Input(dict, doc="the object being grasped")

    def initialise(self) -> None:
        self.problem = ""
        self.sensor = has_jaw_sensor(self.context.description)
        now = self.context.now()
        if self.sensor:
            self._close(now)
            return
        self.phase = "reference"
        self.average = TorqueAverage(self.context.robot, now, self.window_s)

    def _close(self, now: float) -> None:
        self.context.robot.close_gripper()
        travel_s = self.context.description.gripper.travel_time_s
        self.until_s = now + travel_s * 1.1 + 0.02
        self.phase = "closing"

    def update(self) -> Status:
        if self.problem:
            return self.fail(self.problem, self.target)
        now = self.context.now()
        if self.phase == "reference":
            if not self.average.sample(now):
                self.feedback_message = "reading the load cells empty"
                return Status.RUNNING
            self.reference = self.average
            self._close(now)
        if self.phase == "closing":
            if now < self.until_s:
                self.feedback_message = "closing"
                return Status.RUNNING
            if self.sensor:
                return self._judge_by_jaw()
            return self._lift()
        if self.phase == "lifting":
            state = self.follow()
            if state.failed:
                return self.fail(state.reason, self.target)
            if not state.done:
                self.feedback_message = "lifting to weigh"
                return Status.RUNNING
            self.phase = "weighing"
            self.average = TorqueAverage(self.context.robot, now + self.settle_s, self.window_s)
        if now < self.average.end_s - self.window_s:
            self.feedback_message = "settling"
            return Status.RUNNING
        if not self.average.sample(now):
            self.feedback_message = "weighing"
            return Status.RUNNING
        return self._judge_by_weight()

    def _lift(self) -> Status:
        tool = self.tool_m()
        try:
            q_up = self.ik(tool + np.array([0.0, 0.0, self.lift_m]))
        except UnreachableError as error:
            return self.fail(f"unreachable: cannot lift to weigh: {error}", self.target)
        self.start_motion([q_up])
        self.phase = "lifting"
        return Status.RUNNING

    def _judge_by_jaw(self) -> Status:
        opening = self.jaw_opening()
        if opening < self.min_opening:
            self.context.robot.open_gripper()
            return self.fail(
                f"grasp missed: the jaw closed fully "
                f"(opening {opening:.2f} < {self.min_opening:g})",
                self.target,
                code="grasp_missed",
            )
        self.feedback_message = f"holding {object_id(self.target)} (jaw opening {opening:.2f})"
        return Status.SUCCESS

    def _judge_by_weight(self) -> Status:
        context, lifted, reference = self.context, self.average, self.reference
        mass_g = held_mass_g(
            context.arm, lifted.q_rad, lifted.torque_nm, reference.q_rad, reference.torque_nm
        )
        replies = min(len(lifted.torques), len(reference.torques))
        samples = int(context.robot.settings["load_cell_samples"])
        threshold_g = max(
            self.min_mass_g,
            min_held_mass_g(context.arm, context.description, lifted.q_rad, replies, samples),
        )
        if not mass_g >= threshold_g:  # NaN (a pose that cannot weigh) is a miss too
            context.robot.open_gripper()
            return self.fail(
                f"grasp missed: nothing held (weighed {mass_g:.0f} g after lifting, below "
                f"{threshold_g:.0f} g){self._seen_at_spot()}",
                self.target,
                code="grasp_missed",
                mass_g=None if math.isnan(mass_g) else round(mass_g, 1),
            )
        context.robot.set_payload(min(mass_g / 1000.0, 1.5))
        self.feedback_message = f"holding {object_id(self.target)} ({mass_g:.0f} g)"
        return Status.SUCCESS

    def _seen_at_spot(self, within_m: float = 0.02) -> str:
        """What the camera (if any) sees where the object was: still there, or gone."""
        rig = self.context.resources.get("camera")
        point = self.target.get("position_m")
        if rig is None or point is None:
            return ""
        colour = self.target.get("colour")
        detector = rig.detector([colour] if colour else None)
        for detection in detector.detect(rig.read()):
            if float(np.hypot(*(detection.position_m[:2] - np.asarray(point[:2])))) <= within_m:
                return "; the camera still sees it at its spot"
        return "; the camera no longer sees it at its spot"
