"""The robot description: one YAML file that every part of arborist reads.

It holds the DH table, joint limits, motion limits, encoder resolution, link masses, load-cell
calibration and default gains. Values are converted to SI (rad, m, kg, N·m) once, here.
A malformed file raises `RobotDescriptionError`, whose message names the file, line and field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from arborist.yamlsource import FieldReader, Locations, YamlSyntaxError, load_yaml

DEFAULT_ROBOT = "rbe3001"


class RobotDescriptionError(ValueError):
    """A robot description file is malformed; the message names file:line:col and the field."""


_Reader = FieldReader[RobotDescriptionError]
"""Typed field access raising RobotDescriptionError (see `FieldReader`)."""


@dataclass(frozen=True)
class LoadCell:
    """Joint torque sensor: torque_nm = (raw_counts - offset_counts) * scale_nm_per_count."""

    offset_counts: float
    scale_nm_per_count: float
    noise_counts: float


@dataclass(frozen=True)
class Gains:
    """PID gains on joint angle: kp in N·m/rad, ki in N·m/(rad·s), kd in N·m·s/rad."""

    kp: float
    ki: float
    kd: float


@dataclass(frozen=True)
class GainScheduleEntry:
    """PID gains for one payload class, one `Gains` per joint.

    The entry applies while the held mass is at most `max_payload_g` (grams) and above the previous
    entry's bound; entries are ordered by strictly increasing `max_payload_g`.
    """

    payload_class: str
    max_payload_g: float
    gains: tuple[Gains, ...]


@dataclass(frozen=True)
class Joint:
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
    max_torque_nm: float
    link_mass_kg: float
    link_com_m: tuple[float, float, float]
    rotor_inertia_kg_m2: float
    viscous_friction_nm_s_rad: float
    coulomb_friction_nm: float
    load_cell: LoadCell
    gains: Gains


@dataclass(frozen=True)
class Gripper:
    """Gripper jaw opening range (m) and full open-to-close travel time (s)."""

    max_opening_m: float
    travel_time_s: float


@dataclass(frozen=True)
class FirmwareSettings:
    """Defaults the firmware is built with and the host may change at run time."""

    control_rate_hz: int
    watchdog_ms: int
    load_cell_samples: int
    gravity_compensation: bool


@dataclass(frozen=True)
class RobotDescription:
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
    gain_schedule: tuple[GainScheduleEntry, ...] = ()
    """Optional gains by payload class (see `GainScheduleEntry`); empty when the file has none."""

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
    "name", "dh", "limits_deg", "max_velocity_rad_s", "max_accel_rad_s2", "max_torque_nm",
    "link_mass_kg", "link_com_m", "rotor_inertia_kg_m2", "viscous_friction_nm_s_rad",
    "coulomb_friction_nm", "load_cell", "gains",
    "mesh",  # optional CAD model of the link, read by the live view (docs/live-view.md)
}  # fmt: skip
_DH_KEYS = {"theta_offset_deg", "d_m", "a_m", "alpha_deg"}


def _joint(reader: _Reader, data: Any, path: tuple) -> Joint:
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
    cell = reader.get(data, path, "load_cell")
    cell_path = (*path, "load_cell")
    gains = reader.get(data, path, "gains")
    gains_path = (*path, "gains")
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
        max_torque_nm=reader.number(data, path, "max_torque_nm", positive=True),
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
        "gain_schedule",
    }
    for key in data:
        if key not in known:
            raise reader.fail((key,), f"unknown field; expected one of {', '.join(sorted(known))}")
    joints_data = reader.get(data, (), "joints")
    if not isinstance(joints_data, list) or len(joints_data) != 3:
        raise reader.fail(("joints",), "expected a list of 3 joints (arborist drives 3-DoF arms)")
    joints = tuple(_joint(reader, j, ("joints", i)) for i, j in enumerate(joints_data))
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
    gripper = reader.get(data, (), "gripper")
    firmware = reader.get(data, (), "firmware")
    gravity_comp = reader.get(firmware, ("firmware",), "gravity_compensation")
    if not isinstance(gravity_comp, bool):
        raise reader.fail(("firmware", "gravity_compensation"), "expected true or false")
    schedule = (
        _gain_schedule(reader, data["gain_schedule"], joints) if "gain_schedule" in data else ()
    )
    home.setflags(write=False)
    return RobotDescription(
        name=reader.text(data, (), "name"),
        description=reader.text(data, (), "description", default="(no description)"),
        source=locations.file,
        encoder_ticks_per_rev=reader.integer(data, (), "encoder_ticks_per_rev", minimum=16),
        gravity_m_s2=reader.number(data, (), "gravity_m_s2", minimum=0.0),
        joints=joints,
        home_rad=home,
        gripper=Gripper(
            max_opening_m=reader.number(gripper, ("gripper",), "max_opening_m", positive=True),
            travel_time_s=reader.number(gripper, ("gripper",), "travel_time_s", positive=True),
        ),
        firmware=FirmwareSettings(
            control_rate_hz=reader.integer(firmware, ("firmware",), "control_rate_hz", minimum=1),
            watchdog_ms=reader.integer(firmware, ("firmware",), "watchdog_ms", minimum=1),
            load_cell_samples=reader.integer(
                firmware, ("firmware",), "load_cell_samples", minimum=1
            ),
            gravity_compensation=gravity_comp,
        ),
        gain_schedule=schedule,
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
