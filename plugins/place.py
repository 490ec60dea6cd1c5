"""`place`: carry the held object to the bin the sorting rules choose, release it, verify."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Input, Param, Status
from arborist.plugins.skill_support import MotionSkill, object_id
from arborist.plugins.sorting import SortingError

from arborist.kinematics import UnreachableError


class Place(MotionSkill):
    """Choose the bin by colour and weight class (the `sorting:` rules), move above it, release.

    Verifies the release: on the sim the object must have landed in that bin. Records the
    decision and the outcome (bin, where it was released, placed or not) in the run report.
    After the release the gain schedule's empty-gripper gains are sent (weigh sent the payload's).
    Fails with "object dropped" when nothing is held on arrival.
    """

    type_name = "place"
    resources = ("arm", "gripper")
    failure_codes = ("no_bin", "dropped", "misplaced", "no_gains")
    clearance_m = Param(float, 0.08, unit="m", minimum=0.0, maximum=0.4,
                        doc="height the tool rises to first if it is lower")  # fmt: skip
    above_m = Param(float, 0.02, unit="m", minimum=0.0, maximum=0.2,
                    doc="release height above the bin's walls")  # fmt: skip
    min_opening = Param(float, 0.1, minimum=0.0, maximum=1.0,
                        doc="jaw opening below which nothing is held")  # fmt: skip
    target = Input(dict, doc="the held object, with colour and weight_class")

    def initialise(self) -> None:
        self.phase = "moving"
        target = self.target
        self.problem = self.missing("sorting", "world")
        if self.problem:
            return
        rules = self.context.resource("sorting")
        world = self.context.resource("world")
        try:
            self.bin_name = rules.bin_for(target.get("colour"), target.get("weight_class"))
        except SortingError as error:
            self.problem = str(error)
            return
        bins = {b.name: b for b in world.bins}
        bin_ = bins.get(self.bin_name)
        if bin_ is None:
            self.problem = f"bin '{self.bin_name}' is not in world '{world.name}'"
            return
        self.context.report.decided(
            object_id(target), bin=self.bin_name, colour=target.get("colour"),
            weight_class=target.get("weight_class"),
        )  # fmt: skip
        drop = np.array([bin_.position_m[0], bin_.position_m[1], bin_.height_m + self.above_m])
        try:
            q_drop = self.ik(drop)
        except UnreachableError as error:
            self.problem = f"bin '{self.bin_name}' is unreachable: {error}"
            return
        self.start_motion([*self.lift_from_here(self.clearance_m), q_drop])

    def update(self) -> Status:
        target = self.target
        if self.problem:
            return self.fail(self.problem, target, code="no_bin")
        if self.phase == "moving":
            state = self.follow()
            if state.failed:
                return self.fail(state.reason, target, code="not_settled")
            if not state.done:
                self.feedback_message = f"carrying {object_id(target)} to {self.bin_name}"
                return Status.RUNNING
            opening = self.jaw_opening()
            if opening < self.min_opening:
                self.schedule_gains(0.0)  # nothing is held any more: the empty gripper's gains
                return self.fail(
                    f"object dropped: nothing held on arrival at {self.bin_name} "
                    f"(jaw opening {opening:.2f})",
                    target,
                    code="dropped",
                )
            self.released_at_m = self.tool_m().tolist()
            self.context.robot.open_gripper()
            self.schedule_gains(0.0)  # released: back to the empty gripper's gains
            travel_s = self.context.description.gripper.travel_time_s
            self.until_s = self.context.now() + travel_s * 1.1 + 0.02
            self.events_before = len(self.cell.events) if self.cell is not None else 0
            self.phase = "releasing"
        if self.context.now() < self.until_s:
            self.feedback_message = f"releasing {object_id(target)}"
            return Status.RUNNING
        return self._verify(target)

    def _verify(self, target: dict) -> Status:
        oid = object_id(target)
        cell = self.cell
        if cell is None:  # real hardware: the jaw opened above the bin
            self.context.report.done(oid, placed=True, bin=self.bin_name,
                                     released_at_m=self.released_at_m, reason="")  # fmt: skip
            return Status.SUCCESS
        released = [e for e in cell.events[self.events_before :] if e.kind == "released"]
        if not released:
            self.context.report.done(oid, placed=False, bin=None, released_at_m=self.released_at_m)
            return self.fail(
                f"object dropped: nothing was released over {self.bin_name}", target, code="dropped"
            )
        event = released[-1]
        landed = event.detail.get("bin")
        placed = landed == self.bin_name
        self.context.report.done(
            oid, placed=placed, bin=landed, released_at_m=event.detail["released_at_m"],
            object=event.object, reason="" if placed else f"landed in {landed or 'no bin'}",
        )  # fmt: skip
        if not placed:
            return self.fail(
                f"released over {landed or 'the table'}, not {self.bin_name}",
                target,
                code="misplaced",
            )
        self.feedback_message = f"{oid} placed in {self.bin_name}"
        return Status.SUCCESS
