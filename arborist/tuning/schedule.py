"""The gain schedule: PID gains by payload class, picked from the held mass and sent to the arm.

A robot description may carry a `gain_schedule` (see `arborist.robot.GainScheduleEntry`): entries
ordered by increasing `max_payload_g`. A mass of m grams selects the first entry with
m <= max_payload_g (a slightly negative weighing of an empty gripper selects the first entry).
Skills call `apply_for_payload(robot, mass_g)` when the weighing skill has classified an object;
it sends the entry's gains through `Robot.set_gains` (the firmware's PID config server).

`write_schedule` stores a schedule in a description file: it copies the source text, replaces
any existing top-level `gain_schedule:` block (comments elsewhere are kept), checks that the
result loads, and only then writes it.
"""

from __future__ import annotations

import itertools
import math
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arborist.drivers import Robot
from arborist.robot import (
    GainScheduleEntry,
    RobotDescription,
    RobotDescriptionError,
    builtin_robot_path,
    parse_robot,
)
from arborist.yamlsource import YamlSyntaxError, parse_yaml

DEFAULT_ENTRY = "default"
"""The entry name used for a description without a schedule: its joints' own gains."""


class GainScheduleError(ValueError):
    """A mass no schedule entry covers, a bad class list, or a file the schedule cannot go to."""


@dataclass(frozen=True)
class PayloadClass:
    """A payload class to tune for: the name and the heaviest mass it covers, g."""

    name: str
    max_payload_g: float

    def __post_init__(self) -> None:
        if not re.fullmatch(r"[A-Za-z][\w-]*", self.name):
            raise GainScheduleError(
                f"payload class name {self.name!r}: use letters, digits, '_' or '-'"
            )
        if not (math.isfinite(self.max_payload_g) and self.max_payload_g >= 0.0):
            raise GainScheduleError(
                f"payload class '{self.name}': max_payload_g must be >= 0, got {self.max_payload_g}"
            )


DEFAULT_CLASSES = (
    PayloadClass("empty", 0.0),
    PayloadClass("light", 100.0),
    PayloadClass("heavy", 250.0),
)


def parse_classes(text: str) -> tuple[PayloadClass, ...]:
    """Classes from 'empty:0,light:100,heavy:250' (grams), checked to increase strictly."""
    classes: list[PayloadClass] = []
    for part in text.split(","):
        name, sep, grams = part.strip().partition(":")
        if not sep:
            raise GainScheduleError(f"payload class {part.strip()!r}: expected NAME:MAX_GRAMS")
        try:
            bound = float(grams)
        except ValueError:
            raise GainScheduleError(
                f"payload class '{name}': max grams {grams!r} is not a number"
            ) from None
        classes.append(PayloadClass(name.strip(), bound))
    check_classes(classes)
    return tuple(classes)


def check_classes(classes: list[PayloadClass] | tuple[PayloadClass, ...]) -> None:
    """Raise GainScheduleError unless names are unique and max_payload_g strictly increases."""
    if not classes:
        raise GainScheduleError("at least one payload class is needed")
    names = [c.name for c in classes]
    if len(set(names)) != len(names):
        raise GainScheduleError(f"payload class names must be unique, got {names}")
    for a, b in itertools.pairwise(classes):
        if not b.max_payload_g > a.max_payload_g:
            raise GainScheduleError(
                f"payload classes must be ordered by increasing max grams: '{b.name}' "
                f"({b.max_payload_g:g} g) follows '{a.name}' ({a.max_payload_g:g} g)"
            )


def schedule_of(description: RobotDescription) -> tuple[GainScheduleEntry, ...]:
    """The description's schedule, or one 'default' entry made of its joints' gains."""
    if description.gain_schedule:
        return description.gain_schedule
    return (
        GainScheduleEntry(
            payload_class=DEFAULT_ENTRY,
            max_payload_g=math.inf,
            gains=tuple(j.gains for j in description.joints),
        ),
    )


def select_entry(description: RobotDescription, mass_g: float) -> GainScheduleEntry:
    """The schedule entry for a held mass of `mass_g` grams (see the module doc)."""
    if not math.isfinite(mass_g):
        raise GainScheduleError(f"payload mass must be a finite number of grams, got {mass_g}")
    entries = schedule_of(description)
    for entry in entries:
        if mass_g <= entry.max_payload_g:
            return entry
    heaviest = entries[-1]
    raise GainScheduleError(
        f"{description.source}: gain_schedule: no entry covers {mass_g:g} g; the heaviest, "
        f"'{heaviest.payload_class}', covers up to {heaviest.max_payload_g:g} g"
    )


def apply_for_payload(robot: Robot, mass_g: float) -> str:
    """Send the gains of the entry for `mass_g` grams to `robot`; return the entry's class name.

    Sends nothing when the robot already runs those gains. Raises GainScheduleError (sending
    nothing) when no entry covers the mass.
    """
    entry = select_entry(robot.description, mass_g)
    kp = np.array([g.kp for g in entry.gains])
    ki = np.array([g.ki for g in entry.gains])
    kd = np.array([g.kd for g in entry.gains])
    current = (np.asarray(robot.kp), np.asarray(robot.ki), np.asarray(robot.kd))
    if not all(np.array_equal(a, b) for a, b in zip(current, (kp, ki, kd), strict=True)):
        robot.set_gains(kp, ki, kd)
    return entry.payload_class


def _number(value: float, digits: int = 4) -> str:
    """A number as short YAML that PyYAML reads back as a float: `digits` significant digits,
    and a mantissa with a point in exponent form (YAML 1.1 reads '1e-06' as text)."""
    text = f"{value:.{digits}g}"
    if "e" in text and "." not in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def schedule_yaml(
    entries: list[GainScheduleEntry] | tuple[GainScheduleEntry, ...], joint_names: list[str]
) -> str:
    """The `gain_schedule:` block of a description file for `entries` (YAML text)."""
    lines = [
        "# Gains by payload class, written by `arborist tune --auto` (simulator step responses).",
        "# The host sends an entry's gains when the weighing skill classifies a held object:",
        "# the first entry whose max_payload_g is at least the mass.",
        "gain_schedule:",
    ]
    for index, entry in enumerate(entries):
        if len(entry.gains) != len(joint_names):
            raise GainScheduleError(
                f"gain_schedule[{index}] ('{entry.payload_class}'): {len(entry.gains)} gain sets "
                f"for {len(joint_names)} joints ({', '.join(joint_names)})"
            )
        lines.append(f"  - payload_class: {entry.payload_class}")
        lines.append(f"    max_payload_g: {_number(entry.max_payload_g, 12)}")
        lines.append("    gains:")
        for name, gains in zip(joint_names, entry.gains, strict=True):
            lines.append(
                f"      - {{kp: {_number(gains.kp)}, ki: {_number(gains.ki)}, "
                f"kd: {_number(gains.kd)}}}  # {name}"
            )
    return "\n".join(lines) + "\n"


_BLOCK = re.compile(r"^(?:#[^\n]*\n)*gain_schedule:[^\n]*\n(?:(?:[ \t]+[^\n]*|[ \t]*)\n)*", re.M)


def with_schedule(text: str, block: str) -> str:
    """Description text with its top-level gain_schedule block (and the comment lines directly
    above it) replaced by `block`, or `block` appended when it has none."""
    if not text.endswith("\n"):
        text += "\n"
    match = _BLOCK.search(text)
    if match is None:
        return text + "\n" + block
    return text[: match.start()] + block + text[match.end() :]


def check_output(output: str | Path) -> None:
    """Raise GainScheduleError if `output` is a description shipped inside the package: the
    firmware is built from it, and a copy is where a tuned schedule belongs."""
    if Path(output).resolve().parent == builtin_robot_path().parent.resolve():
        raise GainScheduleError(
            f"{output}: refusing to overwrite a description shipped with arborist; "
            "write a copy with --output PATH"
        )


def write_schedule(
    source: str | Path,
    entries: list[GainScheduleEntry] | tuple[GainScheduleEntry, ...],
    output: str | Path,
) -> RobotDescription:
    """Write the description at `source` with `entries` as its gain schedule to `output`.

    Refuses to write the description shipped inside the package. The new text is loaded and
    validated before anything is written (atomically); returns the loaded description.
    """
    source, output = Path(source), Path(output)
    check_output(output)
    try:
        text = source.read_text(encoding="utf-8")
    except OSError as error:
        raise GainScheduleError(f"{source}: cannot read: {error.strerror or error}") from None
    try:
        data, locations = parse_yaml(text, str(source))
        names = [j.name for j in parse_robot(data, locations).joints]
        new_text = with_schedule(text, schedule_yaml(entries, names))
        data, locations = parse_yaml(new_text, str(output))
        description = parse_robot(data, locations)
    except (YamlSyntaxError, RobotDescriptionError) as error:
        raise GainScheduleError(f"cannot write the gain schedule: {error}") from None
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=output.parent, prefix=f".{output.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(new_text)
        os.replace(tmp, output)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return description
