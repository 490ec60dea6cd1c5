"""`detect`: find the objects in a camera frame and put them on the blackboard, robot frame."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Output, Param, Status
from arborist.plugins.skill_support import Skill


class Detect(Skill):
    """Find objects in a camera frame; write them (id, colour, grasp point in m) to `objects`.

    Each object's position_m is its grasp point [x, y, height/2] in the robot frame, ordered
    by x then y; ids are obj-1, obj-2, ... Every detection is recorded in the run report (on the
    sim with the true object it saw). Fails when fewer than `min_objects` are found.
    """

    type_name = "detect"
    failure_codes = ("unknown_colour", "not_found", "stale_frame")
    colours = Param(
        list[str], [], doc="colours to look for (default: every colour the camera knows)"
    )
    object_height_m = Param(float, 0.03, unit="m", minimum=0.001, maximum=0.2,
                            doc="object height, to map each blob at half height")  # fmt: skip
    min_objects = Param(int, 0, minimum=0, doc="fail when fewer objects are found")
    max_frame_age_s = Param(float, 0.0, unit="s", minimum=0.0, maximum=60.0,
                            doc="oldest frame to use; 0: the camera's max_age_s")  # fmt: skip
    objects = Output(list, key="objects", doc="the objects found")

    def setup(self, **kwargs) -> None:
        self.open_camera()  # the camera's first frame is on its way before the first tick

    def update(self) -> Status:
        problem = self.missing("camera")
        if problem:
            return self.fail(problem, code="config")
        rig = self.context.resource("camera")
        known = {c.name for c in rig.colours}
        unknown = [c for c in self.colours if c not in known]
        if unknown:
            return self.fail(
                f"the camera knows no colour(s) {unknown}; it knows {sorted(known)}",
                code="unknown_colour",
            )
        frame = self.fresh_frame(rig, self.max_frame_age_s)
        if isinstance(frame, Status):
            return frame
        detector = rig.detector(self.colours or None, object_height_m=self.object_height_m)
        found = detector.detect(frame.image)
        found.sort(key=lambda d: (round(float(d.position_m[0]), 3), float(d.position_m[1])))
        z = self.object_height_m / 2
        objects = []
        for i, detection in enumerate(found, start=1):
            x, y = (float(v) for v in detection.position_m[:2])
            record = {"id": f"obj-{i}", "colour": detection.colour, "position_m": [x, y, z]}
            objects.append(record)
            self.context.report.detected(
                record["id"], colour=detection.colour, position_m=record["position_m"]
            )
            self._record_truth(record)
        self.objects = objects
        self._publish(rig, objects)
        self.feedback_message = f"{len(objects)} object(s): " + ", ".join(
            f"{o['id']} {o['colour']}" for o in objects
        )
        if len(objects) < self.min_objects:
            return self.fail(
                f"found {len(objects)} object(s), expected at least {self.min_objects}",
                code="not_found",
            )
        return Status.SUCCESS

    def _publish(self, rig, objects: list[dict]) -> None:
        """Show the detections, and once per run the camera's view pyramid, in the live view."""
        view = self.view
        if view is None:
            return
        from arborist.view import Detection

        camera = getattr(rig.calibration, "camera", None)
        if camera is not None and getattr(self, "_camera_shown_in", None) is not view:
            view.publish_camera(camera)
            self._camera_shown_in = view
        view.publish_detections(Detection(tuple(o["position_m"]), o["colour"]) for o in objects)

    def _record_truth(self, record: dict) -> None:
        cell = self.cell
        if cell is None:
            return
        obj = cell.nearest_object(np.asarray(record["position_m"]), within_m=0.03)
        if obj is None:
            return
        self.context.report.object(record["id"])["truth"] = {
            "object": obj.name,
            "colour": obj.colour,
            "mass_g": round(obj.mass_kg * 1000.0, 3),
            "position_m": [float(obj.position_m[0]), float(obj.position_m[1])],
        }
