"""The robot description: one YAML file that every part of arborist reads.

It holds the DH table, joint limits, motion limits, encoder resolution, link masses, load-cell
calibration and default gains. Values are converted to SI (rad, m, kg, N·m) once, here.
A malformed file raises `RobotDescriptionError`, whose message names the file, line and field.
"""

from __future__ import annotations

import datetime
import math
from importlib import resources
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from arborist.yamlsource import FieldReader, Locations, YamlSyntaxError, load_yaml

DEFAULT_ROBOT = "rbe3001"


class RobotDescriptionError(ValueError):
    """A robot description file is malformed; the message names file:line:col and the field."""


_Reader = FieldReader[RobotDescriptionError]
"""Typed field access raising RobotDescriptionError (see `FieldReader`)."""


class LoadCell(msgspec.Struct, frozen=True):
    """Joint torque sensor: torque_nm = (raw_counts - offset_counts) * scale_nm_per_count."""

    offset_counts: float
    scale_nm_per_count: float
    noise_counts: float


class Gains(msgspec.Struct, frozen=True):
    """PID gains on joint angle giving the servo command u in [-1, 1] (-1 = 1.3 ms, 0 = stop,
    +1 = 1.7 ms): kp in 1/rad, ki in 1/(rad·s), kd in s/rad."""

    kp: float
    ki: float
    kd: float


class GainScheduleEntry(msgspec.Struct, frozen=True):
    """PID gains for one payload class, one `Gains` per joint.

    The entry applies while the held mass is at most `max_payload_g` (grams) and above the previous
    entry's bound; entries are ordered by strictly increasing `max_payload_g`.
    """

    payload_class: str
    max_payload_g: float
    gains: tuple[Gains, ...]


class Drive(msgspec.Struct, frozen=True):
    """The joint servos' pulse contract and supply (shared by all joints).

    The firmware's servo command u in [-1, 1] maps to a pulse width: 0 is `stop_pulse_us`,
    -1 and +1 the ends of `pulse_clamp_us`. The pulse repeats every `pwm_period_ms`.
    """

    supply_v: float
    pwm_period_ms: float
    stop_pulse_us: float
    pulse_clamp_us: tuple[float, float]
    min_pulse_offset_us: float
    """Outputs closer than this to stop (but not at it) are pushed out to it, µs."""


class Servo(msgspec.Struct, frozen=True):
    """A continuous-rotation hobby servo as a voltage-driven geared DC motor, at its horn.

    `stall_torque_nm` (N·m) and `no_load_speed_rad_s` (rad/s) hold at `rated_v`; both scale with
    the supply voltage. Within `deadband_us` of stop the servo does not drive; at `full_drive_us`
    from stop it applies the whole supply.
    """

    rated_v: float
    stall_torque_nm: float
    no_load_speed_rad_s: float
    deadband_us: float
    full_drive_us: float


class Gear(msgspec.Struct, frozen=True):
    """The gear pair between servo and joint (teeth counts); ratio = joint_teeth / servo_teeth."""

    servo_teeth: int
    joint_teeth: int

    @property
    def ratio(self) -> float:
        """Reduction from servo horn to joint (2.33 for 36:84)."""
        return self.joint_teeth / self.servo_teeth


class Joint(msgspec.Struct, frozen=True):
    """One revolute joint and the link it moves, in SI units."""

    name: str
    theta_offset_rad: float
    d_m: float
    a_m: float
    alpha_rad: float
    lower_rad: float
    upper_rad: float
    max_velocity_rad_s: float
    max_accel_rad_s2: float
    link_mass_kg: float
    link_com_m: tuple[float, float, float]
    rotor_inertia_kg_m2: float
    viscous_friction_nm_s_rad: float
    coulomb_friction_nm: float
    load_cell: LoadCell
    gains: Gains
    end_stops_rad: tuple[float, float]
    """Hard mechanical stops, rad, at or beyond the limits."""
    motor_polarity: int
    """+1 when a pulse above stop turns the joint toward +q, else -1."""
    encoder_polarity: int
    """+1 when the raw encoder ticks grow toward +q, else -1."""
    servo: Servo
    gear: Gear
    supply_v: float
    """The drive's supply voltage (from `Drive`), which the servo's torque and speed scale with."""

    @property
    def stall_torque_nm(self) -> float:
        """Torque at the joint at full command against a stalled joint, N·m."""
        return self.servo.stall_torque_nm * self.supply_v / self.servo.rated_v * self.gear.ratio

    @property
    def no_load_speed_rad_s(self) -> float:
        """Joint speed at full command with no load, rad/s."""
        return self.servo.no_load_speed_rad_s * self.supply_v / self.servo.rated_v / self.gear.ratio

    @property
    def back_emf_damping_nm_s_rad(self) -> float:
        """The motor's back-EMF damping at the joint (stall torque / no-load speed), N·m·s/rad."""
        return self.stall_torque_nm / self.no_load_speed_rad_s


GRIPPER_FEEDBACK = ("none", "opening_sensor")
"""What the board can sense of the jaw: nothing (the real arm), or an added opening sensor."""


class Gripper(msgspec.Struct, frozen=True):
    """Gripper jaw opening range (m), full open-to-close travel time (s), its servo's pulses."""

    max_opening_m: float
    travel_time_s: float
    open_pulse_us: float
    closed_pulse_us: float
    pwm_period_ms: float
    feedback: str
    """One of GRIPPER_FEEDBACK: "none" means the reported opening is only the last command."""


class Calibration(msgspec.Struct, frozen=True):
    """An arm's home offsets as `arborist calibrate arm` wrote them into the user's description.

    `home_offset_ticks` are the raw encoder readings (ticks, 0..ticks_per_rev) at the
    calibration pose (DH zero); `date` is when they were measured (ISO text).
    """

    home_offset_ticks: tuple[float, ...]
    date: str


class FirmwareSettings(msgspec.Struct, frozen=True):
    """Defaults the firmware is built with and the host may change at run time."""

    control_rate_hz: int
    watchdog_ms: int
    load_cell_samples: int
    gravity_compensation: bool


class RobotDescription(msgspec.Struct, frozen=True):
    """A whole robot description, validated and in SI units."""

    name: str
    description: str
    source: str
    encoder_ticks_per_rev: int
    gravity_m_s2: float
    joints: tuple[Joint, ...]
    home_rad: np.ndarray
    gripper: Gripper
    firmware: FirmwareSettings
    drive: Drive
    gain_schedule: tuple[GainScheduleEntry, ...] = ()
    """Optional gains by payload class (see `GainScheduleEntry`); empty when the file has none."""
    calibration: Calibration | None = None
    """The arm's home offsets, when a calibration was written into the file."""

    @property
    def lower_rad(self) -> np.ndarray:
        """Lower joint limits, rad, shape (n,)."""
        return np.array([j.lower_rad for j in self.joints])

    @property
    def upper_rad(self) -> np.ndarray:
        """Upper joint limits, rad, shape (n,)."""
        return np.array([j.upper_rad for j in self.joints])

    @property
    def max_velocity_rad_s(self) -> np.ndarray:
        """Per-joint speed limits, rad/s."""
        return np.array([j.max_velocity_rad_s for j in self.joints])

    @property
    def max_accel_rad_s2(self) -> np.ndarray:
        """Per-joint acceleration limits, rad/s²."""
        return np.array([j.max_accel_rad_s2 for j in self.joints])

    @property
    def rad_per_tick(self) -> float:
        """Encoder resolution, rad per tick."""
        return 2.0 * math.pi / self.encoder_ticks_per_rev

    @classmethod
    def default(cls) -> RobotDescription:
        """The RBE 3001 arm shipped with arborist."""
        return load_robot(DEFAULT_ROBOT)

    @classmethod
    def from_yaml(cls, path: str | Path) -> RobotDescription:
        """Load and validate a description file."""
        return load_robot(path)


def builtin_robot_path(name: str = DEFAULT_ROBOT) -> Path:
    """The path of a robot description shipped inside the package."""
    return Path(str(resources.files("arborist") / "data" / f"{name}.yaml"))


def resolve_robot_path(name_or_path: str | Path, relative_to: Path | None = None) -> Path:
    """A built-in robot name ('rbe3001') or a file path, relative to a mission's folder if given."""
    text = str(name_or_path)
    if not text.endswith((".yaml", ".yml")) and "/" not in text and "\\" not in text:
        path = builtin_robot_path(text)
        if not path.is_file():
            raise RobotDescriptionError(
                f"unknown built-in robot '{text}'; give a path to a description file "
                f"or one of: {', '.join(builtin_robot_names())}"
            )
        return path
    path = Path(text)
    if not path.is_absolute() and relative_to is not None:
        path = relative_to / path
    return path


def builtin_robot_names() -> list[str]:
    """Names of the robot descriptions shipped with the package."""
    folder = builtin_robot_path().parent
    return sorted(p.stem for p in folder.glob("*.yaml"))


_JOINT_KEYS = {
    "name", "dh", "limits_deg", "max_velocity_rad_s", "max_accel_rad_s2",
    "link_mass_kg", "link_com_m", "rotor_inertia_kg_m2", "viscous_friction_nm_s_rad",
    "coulomb_friction_nm", "load_cell", "gains", "end_stops_deg", "motor_polarity",
    "encoder_polarity", "servo", "gear",
    "mesh",  # optional CAD model of the link, read by the live view (docs/live-view.md)
}  # fmt: skip
_DH_KEYS = {"theta_offset_deg", "d_m", "a_m", "alpha_deg"}
_SERVO_KEYS = {"rated_v", "stall_torque_nm", "no_load_speed_rad_s", "deadband_us", "full_drive_us"}
_GEAR_KEYS = {"servo_teeth", "joint_teeth"}
_CELL_KEYS = {"offset_counts", "scale_nm_per_count", "noise_counts"}
_GAIN_KEYS = {"kp", "ki", "kd"}
_DRIVE_KEYS = {
    "supply_v", "pwm_period_ms", "stop_pulse_us", "pulse_clamp_us", "min_pulse_offset_us",
}  # fmt: skip
_GRIPPER_KEYS = {
    "max_opening_m", "travel_time_s", "open_pulse_us", "closed_pulse_us", "pwm_period_ms",
    "feedback",
}  # fmt: skip
_FIRMWARE_KEYS = {"control_rate_hz", "watchdog_ms", "load_cell_samples", "gravity_compensation"}
_CALIBRATION_KEYS = {"home_offset_ticks", "date"}


def _polarity(reader: _Reader, data: dict, path: tuple, key: str) -> int:
    value = reader.get(data, path, key)
    if isinstance(value, bool) or value not in (1, -1):
        raise reader.fail((*path, key), f"expected 1 or -1, got {value!r}")
    return int(value)


def _servo(reader: _Reader, data: Any, path: tuple) -> Servo:
    reader.mapping(data, path, _SERVO_KEYS)
    servo = Servo(
        rated_v=reader.number(data, path, "rated_v", positive=True),
        stall_torque_nm=reader.number(data, path, "stall_torque_nm", positive=True),
        no_load_speed_rad_s=reader.number(data, path, "no_load_speed_rad_s", positive=True),
        deadband_us=reader.number(data, path, "deadband_us", minimum=0.0),
        full_drive_us=reader.number(data, path, "full_drive_us", positive=True),
    )
    if servo.deadband_us >= servo.full_drive_us:
        raise reader.fail(
            (*path, "deadband_us"),
            f"must be below full_drive_us ({servo.full_drive_us:g}), got {servo.deadband_us:g}",
        )
    return servo


def _gear(reader: _Reader, data: Any, path: tuple) -> Gear:
    reader.mapping(data, path, _GEAR_KEYS)
    return Gear(
        servo_teeth=reader.integer(data, path, "servo_teeth", minimum=1),
        joint_teeth=reader.integer(data, path, "joint_teeth", minimum=1),
    )


def _drive(reader: _Reader, data: Any) -> Drive:
    path: tuple = ("drive",)
    reader.mapping(data, path, _DRIVE_KEYS)
    stop = reader.number(data, path, "stop_pulse_us", positive=True)
    low, high = reader.vector(data, path, "pulse_clamp_us", 2)
    if not 0 < low < stop < high:
        raise reader.fail(
            (*path, "pulse_clamp_us"),
            f"need 0 < low < stop_pulse_us ({stop:g}) < high, got [{low:g}, {high:g}]",
        )
    period_ms = reader.number(data, path, "pwm_period_ms", positive=True)
    if high >= period_ms * 1000.0:
        raise reader.fail(
            (*path, "pwm_period_ms"), f"must be longer than the widest pulse ({high:g} us)"
        )
    minimum = reader.number(data, path, "min_pulse_offset_us", minimum=0.0)
    if minimum >= min(stop - low, high - stop):
        raise reader.fail(
            (*path, "min_pulse_offset_us"), f"must be inside the clamp, got {minimum:g}"
        )
    return Drive(
        supply_v=reader.number(data, path, "supply_v", positive=True),
        pwm_period_ms=period_ms,
        stop_pulse_us=stop,
        pulse_clamp_us=(low, high),
        min_pulse_offset_us=minimum,
    )


def _gripper(reader: _Reader, data: Any) -> Gripper:
    path: tuple = ("gripper",)
    reader.mapping(data, path, _GRIPPER_KEYS)
    period_ms = reader.number(data, path, "pwm_period_ms", positive=True)
    pulses = {}
    for key in ("open_pulse_us", "closed_pulse_us"):
        pulses[key] = reader.number(data, path, key, positive=True)
        if pulses[key] >= period_ms * 1000.0:
            raise reader.fail((*path, key), f"must be shorter than pwm_period_ms ({period_ms:g})")
    feedback = reader.get(data, path, "feedback", "none")
    if feedback not in GRIPPER_FEEDBACK:
        raise reader.fail(
            (*path, "feedback"), f"expected one of {', '.join(GRIPPER_FEEDBACK)}, got {feedback!r}"
        )
    return Gripper(
        max_opening_m=reader.number(data, path, "max_opening_m", positive=True),
        travel_time_s=reader.number(data, path, "travel_time_s", positive=True),
        open_pulse_us=pulses["open_pulse_us"],
        closed_pulse_us=pulses["closed_pulse_us"],
        pwm_period_ms=period_ms,
        feedback=feedback,
    )


def _calibration(reader: _Reader, data: Any, ticks_per_rev: int) -> Calibration:
    path: tuple = ("calibration",)
    reader.mapping(data, path, _CALIBRATION_KEYS)
    offsets = reader.vector(data, path, "home_offset_ticks", 3)
    for i, ticks in enumerate(offsets):
        if not 0 <= ticks < ticks_per_rev:
            raise reader.fail(
                (*path, "home_offset_ticks", i), f"must be in 0..{ticks_per_rev}, got {ticks:g}"
            )
    date = reader.get(data, path, "date")
    if isinstance(date, datetime.date):
        date = date.isoformat()
    if not isinstance(date, str) or not date.strip():
        raise reader.fail((*path, "date"), f"expected a date such as 2026-12-15, got {date!r}")
    return Calibration(home_offset_ticks=offsets, date=date)


def _joint(reader: _Reader, data: Any, path: tuple, supply_v: float) -> Joint:
    if not isinstance(data, dict):
        raise reader.fail(path, "each joint must be a mapping")
    reader.mapping(data, path, _JOINT_KEYS)
    dh = reader.mapping(reader.get(data, path, "dh"), (*path, "dh"), _DH_KEYS)
    dh_path = (*path, "dh")
    lower_deg, upper_deg = reader.vector(data, path, "limits_deg", 2)
    if not lower_deg < upper_deg:
        raise reader.fail(
            (*path, "limits_deg"), f"lower {lower_deg} must be below upper {upper_deg}"
        )
    cell_path = (*path, "load_cell")
    cell = reader.mapping(reader.get(data, path, "load_cell"), cell_path, _CELL_KEYS)
    gains_path = (*path, "gains")
    gains = reader.mapping(reader.get(data, path, "gains"), gains_path, _GAIN_KEYS)
    low_stop, high_stop = reader.vector(data, path, "end_stops_deg", 2)
    if not (low_stop <= lower_deg and high_stop >= upper_deg):
        raise reader.fail(
            (*path, "end_stops_deg"),
            f"the end stops [{low_stop:g}, {high_stop:g}] must lie at or beyond the limits "
            f"[{lower_deg:g}, {upper_deg:g}]",
        )
    return Joint(
        name=reader.text(data, path, "name"),
        theta_offset_rad=math.radians(reader.number(dh, dh_path, "theta_offset_deg")),
        d_m=reader.number(dh, dh_path, "d_m"),
        a_m=reader.number(dh, dh_path, "a_m"),
        alpha_rad=math.radians(reader.number(dh, dh_path, "alpha_deg")),
        lower_rad=math.radians(lower_deg),
        upper_rad=math.radians(upper_deg),
        max_velocity_rad_s=reader.number(data, path, "max_velocity_rad_s", positive=True),
        max_accel_rad_s2=reader.number(data, path, "max_accel_rad_s2", positive=True),
        link_mass_kg=reader.number(data, path, "link_mass_kg", minimum=0.0),
        link_com_m=reader.vector(data, path, "link_com_m", 3),
        rotor_inertia_kg_m2=reader.number(data, path, "rotor_inertia_kg_m2", positive=True),
        viscous_friction_nm_s_rad=reader.number(
            data, path, "viscous_friction_nm_s_rad", minimum=0.0
        ),
        coulomb_friction_nm=reader.number(data, path, "coulomb_friction_nm", minimum=0.0),
        load_cell=LoadCell(
            offset_counts=reader.number(cell, cell_path, "offset_counts"),
            scale_nm_per_count=reader.number(cell, cell_path, "scale_nm_per_count", positive=True),
            noise_counts=reader.number(cell, cell_path, "noise_counts", minimum=0.0),
        ),
        gains=Gains(
            kp=reader.number(gains, gains_path, "kp", minimum=0.0),
            ki=reader.number(gains, gains_path, "ki", minimum=0.0),
            kd=reader.number(gains, gains_path, "kd", minimum=0.0),
        ),
        end_stops_rad=(math.radians(low_stop), math.radians(high_stop)),
        motor_polarity=_polarity(reader, data, path, "motor_polarity"),
        encoder_polarity=_polarity(reader, data, path, "encoder_polarity"),
        servo=_servo(reader, reader.get(data, path, "servo"), (*path, "servo")),
        gear=_gear(reader, reader.get(data, path, "gear"), (*path, "gear")),
        supply_v=supply_v,
    )


_SCHEDULE_KEYS = ("payload_class", "max_payload_g", "gains")


def _schedule_gains(reader: _Reader, data: Any, path: tuple) -> Gains:
    if not isinstance(data, dict):
        raise reader.fail(path, "expected a mapping {kp: .., ki: .., kd: ..}")
    for key in data:
        if key not in ("kp", "ki", "kd"):
            raise reader.fail((*path, key), "unknown field; expected kp, ki, kd")
    return Gains(
        kp=reader.number(data, path, "kp", minimum=0.0),
        ki=reader.number(data, path, "ki", minimum=0.0),
        kd=reader.number(data, path, "kd", minimum=0.0),
    )


def _gain_schedule(
    reader: _Reader, data: Any, joints: tuple[Joint, ...]
) -> tuple[GainScheduleEntry, ...]:
    """The optional `gain_schedule` list: payload classes by increasing max_payload_g (grams)."""
    path: tuple = ("gain_schedule",)
    if not isinstance(data, list) or not data:
        raise reader.fail(path, "expected a non-empty list of entries (omit the field for none)")
    entries: list[GainScheduleEntry] = []
    for index, item in enumerate(data):
        where = (*path, index)
        if not isinstance(item, dict):
            raise reader.fail(where, "each entry must be a mapping")
        for key in item:
            if key not in _SCHEDULE_KEYS:
                raise reader.fail(
                    (*where, key), f"unknown field; expected one of {', '.join(_SCHEDULE_KEYS)}"
                )
        name = reader.text(item, where, "payload_class")
        if any(e.payload_class == name for e in entries):
            raise reader.fail((*where, "payload_class"), f"duplicate payload class '{name}'")
        bound = reader.number(item, where, "max_payload_g", minimum=0.0)
        if entries and bound <= entries[-1].max_payload_g:
            raise reader.fail(
                (*where, "max_payload_g"),
                f"must be above the previous entry's {entries[-1].max_payload_g:g} g "
                "(entries are ordered by increasing max_payload_g)",
            )
        gains = reader.get(item, where, "gains")
        gains_path = (*where, "gains")
        if not isinstance(gains, list) or len(gains) != len(joints):
            raise reader.fail(
                gains_path,
                f"expected a list of {len(joints)} gain sets, one per joint "
                f"({', '.join(j.name for j in joints)}), got {gains!r}",
            )
        entries.append(
            GainScheduleEntry(
                payload_class=name,
                max_payload_g=bound,
                gains=tuple(
                    _schedule_gains(reader, g, (*gains_path, i)) for i, g in enumerate(gains)
                ),
            )
        )
    return tuple(entries)


def parse_robot(data: Any, locations: Locations) -> RobotDescription:
    """Validate already-parsed YAML data as a robot description."""
    reader = FieldReader(locations, RobotDescriptionError)
    if not isinstance(data, dict):
        raise reader.fail((), "a robot description must be a mapping")
    known = {
        "name",
        "description",
        "encoder_ticks_per_rev",
        "gravity_m_s2",
        "joints",
        "home_deg",
        "gripper",
        "firmware",
        "drive",
        "gain_schedule",
        "calibration",
    }
    for key in data:
        if key not in known:
            raise reader.fail((key,), f"unknown field; expected one of {', '.join(sorted(known))}")
    joints_data = reader.get(data, (), "joints")
    if not isinstance(joints_data, list) or len(joints_data) != 3:
        raise reader.fail(("joints",), "expected a list of 3 joints (arborist drives 3-DoF arms)")
    drive = _drive(reader, reader.get(data, (), "drive"))
    joints = tuple(
        _joint(reader, j, ("joints", i), drive.supply_v) for i, j in enumerate(joints_data)
    )
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise reader.fail(("joints",), f"joint names must be unique, got {names}")
    home = np.radians(reader.vector(data, (), "home_deg", len(joints)))
    for i, joint in enumerate(joints):
        if not joint.lower_rad <= home[i] <= joint.upper_rad:
            raise reader.fail(
                ("home_deg", i),
                f"home {math.degrees(home[i]):.1f} deg is outside joint '{joint.name}' limits",
            )
    gripper = _gripper(reader, reader.get(data, (), "gripper"))
    firmware = reader.mapping(reader.get(data, (), "firmware"), ("firmware",), _FIRMWARE_KEYS)
    gravity_comp = reader.get(firmware, ("firmware",), "gravity_compensation")
    if not isinstance(gravity_comp, bool):
        raise reader.fail(("firmware", "gravity_compensation"), "expected true or false")
    schedule = (
        _gain_schedule(reader, data["gain_schedule"], joints) if "gain_schedule" in data else ()
    )
    ticks_per_rev = reader.integer(data, (), "encoder_ticks_per_rev", minimum=16)
    calibration = (
        _calibration(reader, data["calibration"], ticks_per_rev) if "calibration" in data else None
    )
    home.setflags(write=False)
    return RobotDescription(
        name=reader.text(data, (), "name"),
        description=reader.text(data, (), "description", default="(no description)"),
        source=locations.file,
        encoder_ticks_per_rev=ticks_per_rev,
        gravity_m_s2=reader.number(data, (), "gravity_m_s2", minimum=0.0),
        joints=joints,
        home_rad=home,
        gripper=gripper,
        firmware=FirmwareSettings(
            control_rate_hz=reader.integer(firmware, ("firmware",), "control_rate_hz", minimum=1),
            watchdog_ms=reader.integer(firmware, ("firmware",), "watchdog_ms", minimum=1),
            load_cell_samples=reader.integer(
                firmware, ("firmware",), "load_cell_samples", minimum=1
            ),
            gravity_compensation=gravity_comp,
        ),
        drive=drive,
        gain_schedule=schedule,
        calibration=calibration,
    )


def load_robot(name_or_path: str | Path = DEFAULT_ROBOT) -> RobotDescription:
    """Load a built-in robot by name or a description file by path."""
    path = resolve_robot_path(name_or_path)
    try:
        data, locations = load_yaml(path)
    except YamlSyntaxError as error:
        raise RobotDescriptionError(str(error)) from None
    except FileNotFoundError as error:
        raise RobotDescriptionError(str(error)) from None
    return parse_robot(data, locations)
