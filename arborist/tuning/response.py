"""Step responses of one joint on a connected Robot (sim, hid or mock), recorded for metrics.

The procedure, the same on every device level: set the gains under test and the gravity
feed-forward option, hang the payload (simulator only: on the real board the user puts it in the
gripper), go to the start pose (by a smooth trajectory if the arm is elsewhere), hold it for
`settle_s`, then command the step on one joint and sample the joint state every `sample_s` for
`duration_s`, in the robot's clock. The previous gains, options
and payload are restored afterwards, so a tuning run leaves the arm as it found it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from arborist.drivers import Robot
from arborist.robot import Gains, RobotDescription
from arborist.tuning.metrics import StepMetrics, step_metrics

DEFAULT_STEP_DEG = 20.0
DEFAULT_DURATION_S = 1.5
DEFAULT_SETTLE_S = 0.5
DEFAULT_SAMPLE_S = 0.002


def joint_index(description: RobotDescription, joint: str | int) -> int:
    """A joint given by name ('base') or index (0 or '0') as its index; ValueError naming both."""
    names = [j.name for j in description.joints]
    text = str(joint).strip()
    if text in names:
        return names.index(text)
    if text.isdigit() and int(text) < len(names):
        return int(text)
    raise ValueError(
        f"unknown joint {joint!r}; expected one of {', '.join(names)} or 0..{len(names) - 1}"
    )


@dataclass(frozen=True)
class StepTest:
    """One step-response experiment.

    joint: index; step_rad: the step, rad (signed); gains: for the tested joint (None: the
    robot's present gains); the other joints keep theirs. payload_kg: mass in the gripper.
    start_rad: the pose the step starts from (None: the description's home pose).
    """

    joint: int
    step_rad: float
    gains: Gains | None = None
    gravity_compensation: bool = True
    payload_kg: float = 0.0
    duration_s: float = DEFAULT_DURATION_S
    settle_s: float = DEFAULT_SETTLE_S
    sample_s: float = DEFAULT_SAMPLE_S
    start_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        checks = {
            "step_rad": math.isfinite(self.step_rad) and self.step_rad != 0.0,
            "payload_kg": math.isfinite(self.payload_kg) and self.payload_kg >= 0.0,
            "duration_s": math.isfinite(self.duration_s) and self.duration_s > 0.0,
            "settle_s": math.isfinite(self.settle_s) and self.settle_s >= 0.0,
            "sample_s": math.isfinite(self.sample_s) and 0.0 < self.sample_s <= self.duration_s,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"StepTest.{name}: invalid value {getattr(self, name)!r}")
        if self.gains is not None:
            for name in ("kp", "ki", "kd"):
                value = getattr(self.gains, name)
                if not (math.isfinite(value) and value >= 0.0):
                    raise ValueError(f"StepTest.gains.{name}: must be finite and >= 0, got {value}")

    def poses(self, description: RobotDescription) -> tuple[np.ndarray, np.ndarray]:
        """(start, target) joint vectors, rad; ValueError naming the joint if outside its limits."""
        if not 0 <= self.joint < len(description.joints):
            raise ValueError(f"joint index {self.joint} out of range 0..{len(description.joints)}")
        start = (
            np.array(description.home_rad, dtype=float)
            if self.start_rad is None
            else np.array(self.start_rad, dtype=float)
        )
        target = start.copy()
        target[self.joint] += self.step_rad
        for name, pose in (("start", start), ("target", target)):
            for i, joint in enumerate(description.joints):
                if not joint.lower_rad <= pose[i] <= joint.upper_rad:
                    raise ValueError(
                        f"step {name} {math.degrees(pose[i]):.1f} deg on joint '{joint.name}' is "
                        f"outside its limits {math.degrees(joint.lower_rad):.1f}.."
                        f"{math.degrees(joint.upper_rad):.1f} deg; use a smaller or opposite step"
                    )
        return start, target


@dataclass(frozen=True)
class StepResponse:
    """A recorded step: times from the step command (s), joint state arrays of shape (n, 3)."""

    test: StepTest
    t_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    torque_nm: np.ndarray
    start_rad: np.ndarray
    target_rad: np.ndarray
    gains: tuple[np.ndarray, np.ndarray, np.ndarray]
    device: str

    @property
    def joint(self) -> int:
        """The index of the stepped joint."""
        return self.test.joint

    @cached_property
    def metrics(self) -> StepMetrics:
        """Rise time, overshoot, settling and steady-state error of the stepped joint."""
        j = self.joint
        return step_metrics(self.t_s, self.q_rad[:, j], self.start_rad[j], self.target_rad[j])

    @property
    def label(self) -> str:
        """A short legend text: gains, feed-forward and payload."""
        j = self.joint
        gc = "gc on" if self.test.gravity_compensation else "gc off"
        return (
            f"kp={self.gains[0][j]:.4g} ki={self.gains[1][j]:.4g} kd={self.gains[2][j]:.4g}, {gc}, "
            f"{self.test.payload_kg * 1000:g} g"
        )


def run_step(robot: Robot, test: StepTest) -> StepResponse:
    """Run `test` on `robot` and return the recording (see the module doc).

    Checks the poses and gains before anything moves; restores the robot's gains, options and
    payload afterwards, also when the run fails.
    """
    start, target = test.poses(robot.description)
    kp, ki, kd = robot.kp.copy(), robot.ki.copy(), robot.kd.copy()
    saved = (kp.copy(), ki.copy(), kd.copy())
    if test.gains is not None:
        kp[test.joint], ki[test.joint], kd[test.joint] = test.gains.kp, test.gains.ki, test.gains.kd
    saved_gc = bool(robot.settings["gravity_compensation"])
    plant = robot.plant
    saved_payload = float(getattr(plant, "payload_kg", 0.0)) if plant is not None else 0.0
    saved_told = float(robot.settings["payload_kg"])  # what the firmware was told it holds
    rows: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
    try:
        robot.set_gains(kp, ki, kd)
        robot.configure(gravity_compensation=test.gravity_compensation)
        if plant is not None:
            plant.set_payload(test.payload_kg)
        robot.set_payload(test.payload_kg)  # the firmware's gravity feed-forward holds it
        _approach(robot, start, test.sample_s)
        robot.sleep(test.settle_s)
        robot.move_joints(target)
        t0 = robot.now()
        end = t0 + test.duration_s - 1e-9
        status = robot.status()
        rows.append((status.time_s - t0, status.q, status.qd, status.torque))
        while robot.now() < end:
            robot.sleep(test.sample_s)
            status = robot.status()
            if status.time_s - t0 > rows[-1][0]:  # a threaded link may repeat its newest sample
                rows.append((status.time_s - t0, status.q, status.qd, status.torque))
    except BaseException:
        try:  # best effort: the original error is the one to report
            _restore(robot, saved, saved_gc, saved_payload, saved_told)
        except Exception:
            pass
        raise
    _restore(robot, saved, saved_gc, saved_payload, saved_told)
    return StepResponse(
        test=test,
        t_s=np.array([r[0] for r in rows]),
        q_rad=np.array([r[1] for r in rows]),
        qd_rad_s=np.array([r[2] for r in rows]),
        torque_nm=np.array([r[3] for r in rows]),
        start_rad=start,
        target_rad=target,
        gains=(kp, ki, kd),
        device=robot.kind,
    )


APPROACH_TOLERANCE_RAD = 0.02
"""Farther than this from the start pose, the arm gets there by a smooth trajectory first."""


def _approach(robot: Robot, start: np.ndarray, period_s: float) -> None:
    """Bring the arm to `start`: a setpoint if it is close, else the fastest quintic within the
    description's limits, streamed with velocity feed-forward (no jump on the real board)."""
    from arborist.motion import fastest

    here = np.clip(robot.status().q, robot.description.lower_rad, robot.description.upper_rad)
    if np.abs(here - start).max() <= APPROACH_TOLERANCE_RAD:
        robot.move_joints(start)
        return
    trajectory = fastest(here, start, robot.description, "quintic")
    t = 0.0
    while t < trajectory.duration:
        t = min(t + period_s, trajectory.duration)
        q, qd, _ = trajectory.sample(t)
        robot.move_joints(q, qd)
        robot.sleep(period_s)
    robot.move_joints(start)


def _restore(
    robot: Robot, gains: tuple, gravity_compensation: bool, payload_kg: float, told_kg: float
) -> None:
    """Put back the gains, the feed-forward option, the firmware's payload and the plant's."""
    robot.set_gains(*gains)
    robot.configure(gravity_compensation=gravity_compensation)
    robot.set_payload(told_kg)
    if robot.plant is not None:
        robot.plant.set_payload(payload_kg)
