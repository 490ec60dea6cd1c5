"""`weigh` (seed 2.2.8): the held object's mass from the load-cell torques and a tare."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Input, Output, Param, Status
from arborist.plugins.load_cell import PoseMeasurement, has_jaw_sensor, min_held_mass_g
from arborist.plugins.skill_support import object_id

from arborist.weighing import WeighingError, estimate_mass


class Weigh(PoseMeasurement):
    """Weigh the held object at the weighing pose: mass (g) and weight class.

    Averages the load-cell torques (N·m) with the arm still, subtracts the tare taken at the
    same pose empty, solves F = J⁻ᵀτ by least squares (arborist.weighing.estimate_mass) and
    classes the mass with the sorting rules' thresholds, tells the firmware the payload (its
    gravity feed-forward then holds it) and sends the PID gains of the robot description's gain
    schedule for that payload (arborist.tuning.schedule; nothing new without a schedule). Fails
    with "object dropped" when nothing is held (the mass is below the load cells' noise floor,
    or, with a jaw sensor, the jaw closed fully), when the tare is from another pose, and when no
    schedule entry covers the mass.
    """

    type_name = "weigh"
    failure_codes = ("dropped", "bad_tare", "cannot_weigh", "no_weight_class", "no_gains")
    min_opening = Param(float, 0.1, minimum=0.0, maximum=1.0,
                        doc="jaw opening below which nothing is held")  # fmt: skip
    target = Input(dict, doc="the held object")
    tare_in = Input(dict, key="tare", param="tare", doc="from `tare`, at the same pose")
    weighed = Output(dict, key="target", doc="the object with mass_g and weight_class")

    min_mass_g = Param(float, 12.0, unit="g", minimum=0.0, maximum=1000.0,
                       doc="without a jaw sensor: below this nothing is held")  # fmt: skip

    def check(self) -> Status | None:
        if has_jaw_sensor(self.context.description):
            opening = self.jaw_opening()
            if opening < self.min_opening:
                return self.fail(
                    f"object dropped: the jaw closed fully (opening {opening:.2f}) before weighing",
                    self.target,
                    code="dropped",
                )
        tare_pose = np.asarray(self.tare_in["pose_rad"], dtype=float)
        if tare_pose.shape != (3,) or np.abs(tare_pose - self.pose_rad).max() > 1e-6:
            return self.fail(
                f"the tare was taken at {np.degrees(tare_pose).round(2).tolist()} deg, "
                f"not at the weighing pose {list(self.pose_deg)} deg",
                self.target,
                code="bad_tare",
            )
        return None

    def measured(self, q_rad: np.ndarray, torque_nm: np.ndarray) -> Status:
        target = dict(self.target)
        tare = np.asarray(self.tare_in["torque_nm"], dtype=float)
        rules = self.context.resources.get("sorting")
        try:
            weight = estimate_mass(
                self.context.arm, q_rad, torque_nm, tare,
                classes=rules.classes if rules is not None else None,
            )  # fmt: skip
        except WeighingError as error:
            return self.fail(f"cannot weigh: {error}", target, code="cannot_weigh")
        if not has_jaw_sensor(self.context.description):
            samples = int(self.context.robot.settings["load_cell_samples"])
            threshold_g = max(
                self.min_mass_g,
                min_held_mass_g(
                    self.context.arm, self.context.description, q_rad, len(self.samples), samples
                ),
            )
            if weight.mass_g < threshold_g:
                self.context.robot.set_payload(0.0)
                return self.fail(
                    f"object dropped: nothing held at the weighing pose (weighed "
                    f"{weight.mass_g:.0f} g, below {threshold_g:.0f} g)",
                    target,
                    code="dropped",
                )
        self.context.robot.set_payload(min(max(weight.mass_g, 0.0) / 1000.0, 1.5))
        # Where it was weighed and the empty torques there: place checks against them that the
        # object is still held on arrival (the torques go back to tare when it is dropped).
        target["weighed_at"] = {"q_rad": q_rad.tolist(), "tare_nm": tare.tolist()}
        target["mass_g"] = round(weight.mass_g, 2)
        target["weight_class"] = weight.weight_class
        self.context.report.measured(
            object_id(target), mass_g=target["mass_g"], weight_class=weight.weight_class,
            residual_nm=round(weight.residual_nm, 5),
        )  # fmt: skip
        self.weighed = target
        self.feedback_message = (
            f"{object_id(target)}: {weight.mass_g:.1f} g ({weight.weight_class})"
        )
        if weight.weight_class is None and rules is not None:
            return self.fail(
                f"mass {weight.mass_g:.1f} g is in no weight class", target, code="no_weight_class"
            )
        return self.schedule_gains(weight.mass_g, target)
