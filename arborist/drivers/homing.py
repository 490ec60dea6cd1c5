"""Homing an arm: its home offsets from the calibration pose, and what a run does without them.

Every arm's encoder magnets sit at random angles, so a fresh arm does not know where its joints
are. The calibration pose is DH zero (upper arm horizontal, forearm straight down); with the arm
held still there, `calibrate_arm` averages the readings, sends them to the calibration server
(relative: the present pose then reads zero), checks that it does, and stores the offsets in the
board's flash. It is idempotent: an arm already calibrated and reading zero is left as it is.

`ensure_calibrated` is the check a run makes before its tree starts: a real board that is not
calibrated is refused (unless allowed); a simulated one is homed where it powered up (the
calibration pose), as `arborist calibrate arm` would, with a warning.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from arborist.drivers.base import Robot
from arborist.drivers.errors import NotCalibrated

POSE_TEXT = "DH zero: the upper arm horizontal, the forearm pointing straight down"
STILL_TICKS = 3.0
"""Largest spread (ticks, max - min) of a joint's readings while averaging for an arm held still:
quantisation and a little noise, not a hand moving it."""
ZERO_TOLERANCE_RAD = math.radians(0.5)
"""After calibration the pose must read zero within this (rad)."""
SAME_POSE_TICKS = 2.0
"""An arm already calibrated whose pose reads within this of zero (ticks) is left unchanged."""
WRONG_POSE_RAD = math.radians(10.0)
"""A calibrated arm reading farther than this from zero is not in the calibration pose."""


class CalibrationError(ValueError):
    """The arm cannot be calibrated as it is (moving, not in the pose, an encoder fault)."""


@dataclass(frozen=True)
class ArmCalibration:
    """The outcome of `calibrate_arm`.

    home_offset_ticks: raw encoder ticks at the calibration pose; reading_rad: the pose as read
    after calibration (≈ 0); spread_ticks: the readings' spread while averaging, per joint;
    changed: whether the offsets were changed (False: already calibrated in this pose); stored:
    whether the board's flash holds them.
    """

    home_offset_ticks: np.ndarray
    reading_rad: np.ndarray
    spread_ticks: np.ndarray
    changed: bool
    stored: bool


def average_pose(robot: Robot, duration_s: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The mean joint reading (rad) over `duration_s` of robot time and its spread (max - min,
    ticks) per joint."""
    samples = []
    end = robot.now() + duration_s
    while True:
        samples.append(np.asarray(robot.status().q, dtype=float))
        if robot.now() >= end:
            break
        robot.sleep(0.01)
    stack = np.array(samples)
    spread = robot.units.rad_to_ticks(stack.max(axis=0) - stack.min(axis=0))
    return stack.mean(axis=0), spread


def check_encoders(robot: Robot) -> None:
    status = robot.status()
    bad = [robot.description.joints[j].name for j, f in enumerate(status.encoder_fault) if f]
    if bad:
        raise CalibrationError(
            f"encoder fault on joint(s) {', '.join(bad)}: check the encoder board's wiring and "
            "magnet before calibrating (docs/hardware.md, troubleshooting)"
        )


def check_still(robot: Robot, spread_ticks: np.ndarray) -> None:
    """CalibrationError naming the joint if the readings' spread shows the arm moving."""
    moving = np.flatnonzero(spread_ticks > STILL_TICKS)
    if moving.size:
        j = int(moving[0])
        raise CalibrationError(
            f"joint {j} '{robot.description.joints[j].name}' moved by {spread_ticks[j]:.0f} ticks "
            f"while its readings were averaged (at most {STILL_TICKS:g}): hold the arm still in "
            f"the calibration pose ({POSE_TEXT})"
        )


def calibrate_arm(
    robot: Robot, *, average_s: float = 0.5, store: bool = True, force: bool = False
) -> ArmCalibration:
    """Home the arm at the calibration pose (it must be there, still): see the module docstring.

    An arm already calibrated that reads more than WRONG_POSE_RAD from zero is refused as "not in
    the pose" unless `force` (a re-calibration after the magnets were moved). CalibrationError
    says what is wrong; DeviceError comes from the device.
    """
    check_encoders(robot)
    calibrated = robot.status().calibrated
    mean, spread = average_pose(robot, average_s)
    check_still(robot, spread)
    if calibrated:
        off = np.abs(mean)
        worst = int(np.argmax(off))
        if off[worst] > WRONG_POSE_RAD and not force:
            raise CalibrationError(
                f"the arm reads {np.degrees(mean).round(1).tolist()} deg: joint {worst} "
                f"'{robot.description.joints[worst].name}' is {math.degrees(off[worst]):.1f} deg "
                f"from the calibration pose ({POSE_TEXT}); move it there, or pass --force to "
                "re-calibrate at this pose"
            )
        if (robot.units.rad_to_ticks(off) <= SAME_POSE_TICKS).all():
            offsets, stored = robot.read_calibration(store=store)
            robot.stop()
            return ArmCalibration(offsets, mean, spread, changed=False, stored=stored)
    offsets = robot.calibrate(store=store, measured_rad=mean)
    robot.sleep(0.1)
    reading, spread_after = average_pose(robot, average_s)
    check_zero(reading)
    return ArmCalibration(offsets, reading, np.maximum(spread, spread_after), True, store)


def check_zero(reading_rad: np.ndarray) -> None:
    """CalibrationError unless the pose reads zero (within ZERO_TOLERANCE_RAD) after calibration."""
    worst = int(np.argmax(np.abs(reading_rad)))
    if abs(reading_rad[worst]) > ZERO_TOLERANCE_RAD:
        raise CalibrationError(
            f"after calibration the pose reads {np.degrees(reading_rad).round(2).tolist()} deg, "
            f"not zero (joint {worst} off by {math.degrees(abs(reading_rad[worst])):.2f} deg, "
            f"tolerance {math.degrees(ZERO_TOLERANCE_RAD):g} deg): the arm moved, or the board "
            "did not take the calibration"
        )


def ensure_calibrated(
    robot: Robot, *, allow_uncalibrated: bool = False, warn: Callable[[str], None] = print
) -> str:
    """What a run does about the arm's calibration before its tree starts; returns what it did
    ("calibrated", "homed at power-up", "allowed uncalibrated").

    A calibrated arm passes. With `allow_uncalibrated` an uncalibrated one is left so (a mission
    that homes with the node `calibrate` itself), with a `warn`ing. Otherwise a real board (hid)
    raises NotCalibrated, before anything moves, and a simulated or mock arm is homed at its
    power-up pose (the calibration pose) and stored, exactly as `arborist calibrate arm` would,
    after a `warn`ing.
    """
    if robot.status().calibrated:
        return "calibrated"
    if allow_uncalibrated:
        warn(
            "the arm is not calibrated (--allow-uncalibrated): its drives stay at stop until "
            "the mission calibrates it (node `calibrate`)"
        )
        return "allowed uncalibrated"
    if robot.kind == "hid":
        raise NotCalibrated(
            f"the arm (serial {robot.serial or 'unknown'}) is not calibrated, so nothing was "
            "moved: put it in the calibration pose and run `arborist calibrate arm --device hid "
            "--robot YOUR-ARM.yaml`, or pass --allow-uncalibrated to a mission that calibrates "
            "it itself (node `calibrate`)"
        )
    warn(
        f"the simulated arm (serial {robot.serial}) is not calibrated: homing it at its power-up "
        f"pose ({POSE_TEXT}), as `arborist calibrate arm` does"
    )
    calibrate_arm(robot)
    return "homed at power-up"


_HOMED_FLASH: dict[tuple, bytes] = {}
"""Per simulated arm (description, arm_seed), the flash of one homing: later connections power up
calibrated from it, as a real arm does after `calibrate arm`, without homing again."""


def connect_homed(kind: str = "sim", **options) -> Robot:
    """A connected arm ready to move: on sim a fresh simulated arm (its flash not kept on disk)
    calibrated as if homed at its power-up pose; on hid the board, which must be calibrated
    (NotCalibrated otherwise). For tools that run many short experiments (tuning)."""
    from arborist.drivers import connect

    key = None
    if kind == "sim":
        options.setdefault("persist", False)
        robot_arg = options.get("robot")
        source = getattr(robot_arg, "source", robot_arg)
        key = (str(source), options.get("arm_seed", 0), repr(options.get("sim_options")))
        if key in _HOMED_FLASH:
            options["sim_options"] = {**(options.get("sim_options") or {}),
                                      "flash": _HOMED_FLASH[key]}  # fmt: skip
    robot = connect(kind, **options)
    try:
        if not robot.status().calibrated:
            if robot.kind == "hid":
                raise NotCalibrated(
                    "the arm is not calibrated: run `arborist calibrate arm --device hid` first"
                )
            calibrate_arm(robot, average_s=0.1)
            firmware = getattr(getattr(robot.link, "transport", None), "firmware", None)
            if key is not None and firmware is not None:
                _HOMED_FLASH[key] = bytes(firmware.flash())
    except BaseException:
        robot.close()
        raise
    return robot
