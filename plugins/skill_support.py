"""What the skills share: the object record on the blackboard, failure reporting, the gripper.

An object on the blackboard is a dict: `id` (text), `colour`, `position_m` ([x, y, z] of its
grasp point, robot frame, m) and, once weighed, `mass_g` and `weight_class`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from arborist.behaviours import Node, Status
from arborist.behaviours.failures import GENERIC

__all__ = ["MotionSkill", "Skill", "grasp_point", "object_id"]


def object_id(target: dict[str, Any]) -> str:
    """The id of an object record (its `id`, else `?`)."""
    return str(target.get("id", "?"))


def grasp_point(target: dict[str, Any], where: str) -> np.ndarray:
    """The object's grasp point [x, y, z] in m; ValueError naming the node if it has none."""
    value = target.get("position_m")
    point = np.asarray(value if value is not None else [], dtype=float).reshape(-1)
    if point.shape != (3,) or not np.isfinite(point).all():
        raise ValueError(
            f"{where}: object {object_id(target)} has no position_m [x, y, z], got {value!r}"
        )
    return point


class Skill(Node):
    """A robot skill: a leaf node with helpers for the run report and the simulated cell.

    Every skill can fail with `config` (a mission section it needs is missing).
    """

    failure_codes = ("config",)

    def fail(
        self,
        reason: str,
        target: dict[str, Any] | None = None,
        *,
        code: str = GENERIC,
        **fields: Any,
    ) -> Status:
        """Record a failure with its reason code (one of the class's `failure_codes`) and
        return FAILURE.

        With a target, the failure goes on the object's report entry (a retry failing the same
        way, same node and code, counts `attempts` on the previous entry and keeps its latest
        text) and its `done` stage says placed: false
        with this (latest) reason; a later successful place overwrites both.
        """
        super().fail(reason, code=code)
        if target is not None:
            oid = object_id(target)
            failures = self.context.report.object(oid)["failures"]
            last = failures[-1] if failures else None
            if (
                last is not None
                and last.get("node") == self.name
                and last.get("code") == code
                and (code != GENERIC or last["reason"] == reason)
            ):
                # a retry failing the same way (same node, same code): counted, latest text kept
                last["attempts"] = last.get("attempts", 1) + 1
                last["reason"] = reason
            else:
                self.context.report.failed(oid, reason, code=code, node=self.name, **fields)
            self.context.report.done(oid, placed=False, reason=reason, code=code)
        else:
            self.context.log(reason, level="warning", node=self.name)
        return Status.FAILURE

    @property
    def view(self) -> Any:
        """The run's live view (arborist.view.LiveView) or None; its publish_* never block."""
        return getattr(self.context, "view", None)

    @property
    def cell(self) -> Any:
        """The simulated cell (arborist.world.cell.Cell) or None on hardware / without a world."""
        return self.context.resources.get("cell")

    def missing(self, *sections: str) -> str:
        """A failure reason if the mission lacks a section this skill needs, else ''."""
        absent = [s for s in sections if s not in self.context.resources]
        if not absent:
            return ""
        return f"needs the mission section(s) {', '.join(f'{s}:' for s in absent)}"

    def open_camera(self) -> None:
        """Open the mission's camera (if it has one) before the first tick: for setup()."""
        context = self._context
        rig = context.resources.get("camera") if context is not None else None
        if rig is not None:
            rig.open()

    def fresh_frame(
        self, rig: Any, max_age_s: float = 0.0, target: dict[str, Any] | None = None
    ) -> Any:
        """The newest camera frame (arborist.vision.sources.Frame) no older than `max_age_s`
        (0: the camera section's max_age_s), or a Status: RUNNING while waiting for one (for
        that long after the node started), then FAILURE with code `stale_frame`. Never waits
        for the camera within a tick."""
        limit_s = max_age_s or rig.max_age_s
        now = self.context.now()
        if self.status != Status.RUNNING:
            self._frame_wait_from_s = now
        frame = rig.frame()
        if frame is not None and frame.age_s(now) <= limit_s:
            return frame
        if now - self._frame_wait_from_s <= limit_s:
            self.feedback_message = "waiting for a camera frame"
            return Status.RUNNING
        newest = "none yet" if frame is None else f"{frame.age_s(now):.3f} s old"
        return self.fail(
            f"no camera frame newer than {limit_s:g} s (newest: {newest})",
            target,
            code="stale_frame",
        )

    def schedule_gains(self, mass_g: float, target: dict[str, Any] | None = None) -> Status:
        """Send the gain schedule's gains for a held payload of `mass_g` g (0: empty gripper).

        SUCCESS (the entry's class goes to the object's report entry as `gains`), or FAILURE,
        sending nothing, when no entry of the schedule covers the mass (without a target, the
        failure is only logged as a warning).
        """
        from arborist.tuning.schedule import GainScheduleError, apply_for_payload

        try:
            entry = apply_for_payload(self.context.robot, mass_g)
        except GainScheduleError as error:
            return self.fail(f"no gains for this payload: {error}", target, code="no_gains")
        if target is not None:
            self.context.report.object(object_id(target))["gains"] = entry
        return Status.SUCCESS

    def jaw_opening(self) -> float:
        """The gripper opening now, 0 closed .. 1 open (a held object stops the jaw in the sim)."""
        measured = float(self.context.robot.status().gripper_opening)
        cell = self.cell
        return cell.jaw_opening(measured) if cell is not None else measured

    def tool_m(self) -> np.ndarray:
        """Where the tool is by the measured joint angles, m."""
        q = np.asarray(self.context.robot.status().q, dtype=float)
        return np.asarray(self.context.arm.fk(q), dtype=float).reshape(3)


class MotionSkill(Skill):
    """A skill that moves the arm: plan with `start_motion`, then `follow()` each tick.

    It commands the arm (`resources`), so a halt holds the arm where it is; a motion that does
    not settle fails with `not_settled`.
    """

    resources = ("arm",)
    failure_codes = ("not_settled",)

    def start_motion(self, waypoints_rad: list[np.ndarray], **settle: Any) -> None:
        """Plan the fastest chain of moves through the waypoints from the present pose."""
        from arborist.plugins.motion_exec import JointMotion

        self.motion = JointMotion(
            self.context.robot, self.context.description, waypoints_rad, **settle
        )
        view = self.view
        if view is not None:  # the planned tool path, drawn in the live view
            view.publish_trajectory(self.context.arm.fk(self.motion.joint_path()))

    def follow(self) -> Any:
        """Send this tick's setpoint; the MotionState (done / failed with reason / running)."""
        return self.motion.step(self.context.now())

    def ik(self, point_m: np.ndarray, elbow: str = "up") -> np.ndarray:
        """Joint angles (rad) for a tool position (m); UnreachableError says why not."""
        return np.asarray(self.context.arm.ik(np.asarray(point_m, dtype=float), elbow), dtype=float)

    def lift_from_here(self, clearance_z_m: float) -> list[np.ndarray]:
        """A waypoint straight above the tool at `clearance_z_m` if the tool is lower, else []."""
        from arborist.plugins.motion_exec import lift_waypoint

        q = np.asarray(self.context.robot.status().q, dtype=float)
        try:
            lift = lift_waypoint(self.context.arm, q, clearance_z_m)
        except ValueError:  # straight up is out of reach: move directly
            return []
        return [] if lift is None else [lift]
