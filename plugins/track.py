"""`track` (seed 2.2.7.1): follow a moving object with the arm, from the tracker's estimate."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Input, Param, Status
from arborist.plugins.skill_support import MotionSkill, grasp_point, object_id

from arborist.kinematics import UnreachableError
from arborist.vision import Tracker
from arborist.vision.tracking import preload


class Track(MotionSkill):
    """Hold the tool `hover_m` above a moving object for `duration_s`, aiming where it will be.

    Each new camera frame feeds a Tracker (ids, alpha-beta velocity) at the frame's capture time;
    the frames come from the camera's capture (never waited for in a tick), so with a camera
    latency the track is predicted from when the picture was taken. Each tick the tool goal is
    the track's position predicted to now plus `lookahead_s`, sent as joint setpoints with the
    velocity feed-forward J⁻¹v, limited to the joints' speed. Fails with `stale_frame` when the
    newest frame is older than `max_frame_age_s`. Records the tracking error (tool
    vs object, from the sim's truth or else the track) in the run report. Fails if the track is
    lost or the object leaves the arm's reach.
    """

    type_name = "track"
    failure_codes = ("lost", "unreachable", "stale_frame")
    duration_s = Param(float, 5.0, unit="s", minimum=0.1, maximum=600.0, doc="how long to follow")
    hover_m = Param(float, 0.05, unit="m", minimum=0.0, maximum=0.2, doc="height above it")
    camera_hz = Param(float, 20.0, unit="Hz", minimum=1.0, maximum=100.0,
                      doc="frames per second expected (lost after a second of them)")  # fmt: skip
    max_frame_age_s = Param(float, 0.0, unit="s", minimum=0.0, maximum=60.0,
                            doc="oldest frame to use; 0: the camera's max_age_s")  # fmt: skip
    lookahead_s = Param(float, 0.05, unit="s", minimum=0.0, maximum=1.0,
                        doc="how far ahead to aim, for the control lag")  # fmt: skip
    gate_m = Param(float, 0.03, unit="m", minimum=0.001, maximum=0.2,
                   doc="tracker gate: furthest jump between frames")  # fmt: skip
    object_height_m = Param(float, 0.03, unit="m", minimum=0.001, maximum=0.2,
                            doc="object height, to map each blob at half height")  # fmt: skip
    target = Input(dict, doc="the object to follow (as detect wrote it)")

    def setup(self, **kwargs) -> None:
        super().setup(**kwargs)
        preload()  # the tracker's solver, before the run's first tick rather than inside one
        self.open_camera()  # the camera's first frame is on its way before the first tick

    def initialise(self) -> None:
        self.problem = self.missing("camera")
        if self.problem:
            return
        target = self.target
        self.start_xyz = grasp_point(target, f"node '{self.name}'")
        rig = self.context.resource("camera")
        self.rig = rig
        self.detector = rig.detector([target.get("colour")], object_height_m=self.object_height_m)
        self.tracker = Tracker(gate_m=self.gate_m, max_lost_frames=int(self.camera_hz))
        self.track_id: int | None = None
        self.last_frame = 0
        self.begin_s = self.context.now()
        self.q_cmd = np.asarray(self.context.robot.status().q, dtype=float)
        self.errors_m: list[float] = []
        self.last_s = self.context.now()
        self.frame_s = self.context.now()

    def _look(self) -> Status | None:
        frame = self.fresh_frame(self.rig, self.max_frame_age_s, self.target)
        if isinstance(frame, Status):
            return frame if frame == Status.FAILURE else None
        if frame.number == self.last_frame:
            return None
        self.last_frame, self.frame_s = frame.number, frame.time_s
        tracks = self.tracker.update(self.detector.detect(frame.image), frame.time_s)
        publish = getattr(self.view, "publish_tracks", None)  # the run's recording, if any
        if publish is not None:
            publish(tracks, frame.time_s)
        if self.track_id is None and tracks:
            nearest = min(
                tracks, key=lambda t: float(np.hypot(*(t.position_m - self.start_xyz[:2])))
            )
            if float(np.hypot(*(nearest.position_m - self.start_xyz[:2]))) <= 0.05:
                self.track_id = nearest.id

    def update(self) -> Status:
        if self.problem:
            return self.fail(self.problem, self.target, code="config")
        now = self.context.now()
        target = self.target
        failed = self._look()
        if failed is not None:
            return failed
        track = self.tracker.track(self.track_id) if self.track_id is not None else None
        if track is None:
            if now - self.begin_s > 0.5:
                return self.fail(
                    f"lost {object_id(target)}: no track near where it was seen",
                    target,
                    code="lost",
                )
            return Status.RUNNING
        ahead_s = now - self.frame_s + self.lookahead_s
        xy = track.predict(ahead_s)
        goal = np.array([xy[0], xy[1], self.start_xyz[2] + self.hover_m])
        try:
            q_goal = self.ik(goal)
        except UnreachableError as error:
            return self.fail(f"the object moved out of reach: {error}", target, code="unreachable")
        v = np.array([track.velocity_m_s[0], track.velocity_m_s[1], 0.0])
        qd = np.asarray(self.context.arm.joint_velocity(q_goal, v), dtype=float)
        dt = max(now - self.last_s, 1e-3)
        self.last_s = now
        vmax = self.context.description.max_velocity_rad_s
        self.q_cmd = self.q_cmd + np.clip(q_goal - self.q_cmd, -vmax * dt, vmax * dt)
        self.context.robot.move_joints(self.q_cmd, np.clip(qd, -vmax, vmax))
        self._measure(now, track)
        if now - self.begin_s >= self.duration_s:
            return self._finish(target)
        self.feedback_message = f"following {object_id(target)} (track {track.id})"
        return Status.RUNNING

    def _measure(self, now: float, track) -> None:
        if now - self.begin_s < 1.0:  # the first second is the catch-up, not tracking
            return
        tool = self.tool_m()
        cell = self.cell
        truth = cell.nearest_object(track.position_m, within_m=0.05) if cell is not None else None
        xy = truth.position_m if truth is not None else track.position_m
        self.errors_m.append(float(np.hypot(*(tool[:2] - xy))))

    def _finish(self, target: dict) -> Status:
        errors = np.asarray(self.errors_m) if self.errors_m else np.zeros(1)
        mean_mm, max_mm = float(errors.mean() * 1000), float(errors.max() * 1000)
        self.context.report.done(
            object_id(target), tracked_s=round(self.duration_s, 3),
            mean_error_mm=round(mean_mm, 2), max_error_mm=round(max_mm, 2),
        )  # fmt: skip
        self.feedback_message = f"followed for {self.duration_s:g} s, error {mean_mm:.1f} mm mean"
        return Status.SUCCESS
