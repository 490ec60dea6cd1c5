"""`place`: carry the held object to the bin the sorting rules choose, release it, verify."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Input, Param, Status
from arborist.plugins.load_cell import TorqueAverage, has_jaw_sensor, held_mass_g, min_held_mass_g
from arborist.plugins.skill_support import MotionSkill, object_id
from arborist.plugins.sorting import SortingError

from arborist.kinematics import UnreachableError


class Place(MotionSkill):
    """Choose the bin by colour and weight class (the `sorting:` rules), move above it, release.

    Verifies the release: on the sim the object must have landed in that bin. Records the
    decision and the outcome (bin, where it was released, placed or not) in the run report.
    After the release the gain schedule's empty-gripper gains are sent (weigh sent the payload's)
    and the firmware's payload is set to 0. Fails with "object dropped" when nothing is held on
    arrival: without a jaw sensor, when the load cells weigh less than half the object's mass
    against the tare that weigh used (the torques went back to tare); with one, when the jaw
    closed fully.
    """

    type_name = "place"
    resources = ("arm", "gripper")
    failure_codes = ("no_bin", "dropped", "misplaced", "no_gains")
    clearance_m = Param(float, 0.08, unit="m", minimum=0.0, maximum=0.4,
                        doc="height the tool rises to first if it is lower")  # fmt: skip
    above_m = Param(float, 0.02, unit="m", minimum=0.0, maximum=0.2,
                    doc="release height above the bin's walls")  # fmt: skip
    min_opening = Param(float, 0.1, minimum=0.0, maximum=1.0,
                        doc="with a jaw sensor: opening below which nothing is held")  # fmt: skip
    check_s = Param(float, 0.1, unit="s", minimum=0.01, maximum=2.0,
                    doc="without one: load-cell averaging before the release")  # fmt: skip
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
            if has_jaw_sensor(self.context.description) or "weighed_at" not in target:
                dropped = self._dropped_by_jaw()
                if dropped:
                    return self._dropped(dropped, target)
                return self._release(target)
            self.phase = "checking"
            self.average = TorqueAverage(self.context.robot, self.context.now(), self.check_s)
        if self.phase == "checking":
            if not self.average.sample(self.context.now()):
                self.feedback_message = f"checking {object_id(target)} is still held"
                return Status.RUNNING
            dropped = self._dropped_by_weight(target)
            if dropped:
                return self._dropped(dropped, target)
            return self._release(target)
        if self.context.now() < self.until_s:
            self.feedback_message = f"releasing {object_id(target)}"
            return Status.RUNNING
        return self._verify(target)

    def _dropped_by_jaw(self) -> str:
        opening = self.jaw_opening()
        return f"jaw opening {opening:.2f}" if opening < self.min_opening else ""

    def _dropped_by_weight(self, target: dict) -> str:
        """Why the load cells say nothing is held any more ('' while it is)."""
        context, average = self.context, self.average
        weighed = target["weighed_at"]
        mass_g = held_mass_g(
            context.arm, average.q_rad, average.torque_nm,
            np.asarray(weighed["q_rad"]), np.asarray(weighed["tare_nm"]),
        )  # fmt: skip
        samples = int(context.robot.settings["load_cell_samples"])
        floor_g = min_held_mass_g(
            context.arm, context.description, average.q_rad, len(average.torques), samples
        )
        expected_g = float(target.get("mass_g", 0.0))
        if mass_g >= max(floor_g, 0.5 * expected_g):
            return ""
        return f"the load cells weigh {mass_g:.0f} g of its {expected_g:.0f} g"

    def _dropped(self, why: str, target: dict) -> Status:
        self.context.robot.set_payload(0.0)
        self.schedule_gains(0.0)  # nothing is held any more: the empty gripper's gains
        return self.fail(
            f"object dropped: nothing held on arrival at {self.bin_name} ({why})",
            target,
            code="dropped",
        )

    def _release(self, target: dict) -> Status:
        self.released_at_m = self.tool_m().tolist()
        self.context.robot.open_gripper()
        self.context.robot.set_payload(0.0)
        self.schedule_gains(0.0)  # released: back to the empty gripper's gains
        travel_s = self.context.description.gripper.travel_time_s
        self.until_s = self.context.now() + travel_s * 1.1 + 0.02
        self.events_before = len(self.cell.events) if self.cell is not None else 0
        self.phase = "releasing"
        self.feedback_message = f"releasing {object_id(target)}"
        return Status.RUNNING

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
