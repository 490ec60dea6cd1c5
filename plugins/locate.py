"""`locate`: look again for one object near where it was last seen, and update its position."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Input, Output, Param, Status
from arborist.plugins.skill_support import Skill, grasp_point


class Locate(Skill):
    """Look again for the target (same colour, within `search_radius_m` of where it was seen).

    Updates the target's position (e.g. before a retried grasp, after the object was nudged);
    fails with "object not found" when nothing of its colour is near.
    """

    type_name = "locate"
    failure_codes = ("not_found", "stale_frame")
    search_radius_m = Param(float, 0.05, unit="m", minimum=0.001, maximum=0.5,
                            doc="how far from its last position the object may be")  # fmt: skip
    object_height_m = Param(float, 0.03, unit="m", minimum=0.001, maximum=0.2,
                            doc="object height, to map each blob at half height")  # fmt: skip
    max_frame_age_s = Param(float, 0.0, unit="s", minimum=0.0, maximum=60.0,
                            doc="oldest frame to use; 0: the camera's max_age_s")  # fmt: skip
    target = Input(dict, doc="the object to look for")
    located = Output(dict, key="target", doc="the object with its new position")

    def setup(self, **kwargs) -> None:
        self.open_camera()  # the camera's first frame is on its way before the first tick

    def update(self) -> Status:
        problem = self.missing("camera")
        if problem:
            return self.fail(problem, self.target, code="config")
        target = dict(self.target)
        last = grasp_point(target, f"node '{self.name}'")
        colour = target.get("colour")
        rig = self.context.resource("camera")
        frame = self.fresh_frame(rig, self.max_frame_age_s, self.target)
        if isinstance(frame, Status):
            return frame
        detector = rig.detector([colour] if colour else None, object_height_m=self.object_height_m)
        found = detector.detect(frame.image)
        best, best_d = None, self.search_radius_m
        for detection in found:
            d = float(np.hypot(*(detection.position_m[:2] - last[:2])))
            if d <= best_d:
                best, best_d = detection, d
        if best is None:
            return self.fail(
                f"object not found: no {colour} object within {self.search_radius_m * 100:g} cm "
                f"of ({last[0]:.3f}, {last[1]:.3f}) m",
                target,
                code="not_found",
            )
        x, y = (float(v) for v in best.position_m[:2])
        target["position_m"] = [x, y, float(last[2])]
        self.located = target
        self.feedback_message = (
            f"{target.get('id')} at ({x:.3f}, {y:.3f}) m, moved {best_d * 1000:.1f} mm"
        )
        return Status.SUCCESS
