"""The robot description: the default file loads, and malformed files name the field."""

import math
import textwrap

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist.robot import (
    RobotDescription,
    RobotDescriptionError,
    builtin_robot_path,
    load_robot,
    parse_robot,
)
from arborist.yamlsource import parse_yaml


def test_default_robot_is_the_rbe3001_arm():
    robot = RobotDescription.default()
    assert robot.name == "rbe3001"
    assert [j.d_m for j in robot.joints] == [0.135, 0.0, 0.0]
    assert [j.a_m for j in robot.joints] == [0.0, 0.175, 0.16928]
    assert robot.joints[2].theta_offset_rad == pytest.approx(-math.pi / 2)
    assert robot.encoder_ticks_per_rev == 4096
    assert np.all(robot.lower_rad < robot.upper_rad)


def _write(tmp_path, text):
    path = tmp_path / "arm.yaml"
    path.write_text(textwrap.dedent(text))
    return path


def _default_text():
    return builtin_robot_path().read_text()


def test_user_file_loads(tmp_path):
    path = _write(tmp_path, _default_text().replace("name: rbe3001", "name: my_arm"))
    assert load_robot(path).name == "my_arm"


def test_bad_number_names_file_line_and_field(tmp_path):
    text = _default_text().replace("link_mass_kg: 0.20", "link_mass_kg: strong")
    path = _write(tmp_path, text)
    with pytest.raises(RobotDescriptionError) as error:
        load_robot(path)
    message = str(error.value)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "strong" in t)
    assert f"{path}:{line}:" in message
    assert "joints[2].link_mass_kg" in message


def test_missing_field_is_named(tmp_path):
    text = _default_text().replace("    max_accel_rad_s2: 8.0\n", "", 1)
    with pytest.raises(
        RobotDescriptionError, match=r"joints\[0\].*missing field 'max_accel_rad_s2'"
    ):
        load_robot(_write(tmp_path, text))


def test_inverted_limits_are_rejected(tmp_path):
    text = _default_text().replace("limits_deg: [-15.0, 135.0]", "limits_deg: [135.0, -15.0]")
    with pytest.raises(RobotDescriptionError, match=r"joints\[1\].limits_deg"):
        load_robot(_write(tmp_path, text))


def test_unknown_field_is_rejected(tmp_path):
    with pytest.raises(RobotDescriptionError, match="wheels"):
        load_robot(_write(tmp_path, _default_text() + "wheels: 4\n"))


def test_syntax_error_names_the_line(tmp_path):
    path = _write(tmp_path, "name: [unclosed\n")
    with pytest.raises(RobotDescriptionError, match=rf"{path}:\d+:\d+"):
        load_robot(path)


def test_missing_file_and_unknown_builtin(tmp_path):
    with pytest.raises(RobotDescriptionError, match="cannot read"):
        load_robot(tmp_path / "nope.yaml")
    with pytest.raises(RobotDescriptionError, match="unknown built-in robot 'ur5'"):
        load_robot("ur5")


# ---------------------------------------------------------------------- gain_schedule (issue 10)
_SCHEDULE = """
gain_schedule:
  - payload_class: empty
    max_payload_g: 0
    gains:
      - {kp: 60, ki: 100, kd: 3}
      - {kp: 61, ki: 101, kd: 3.1}
      - {kp: 40, ki: 60, kd: 2}
  - payload_class: heavy
    max_payload_g: 250
    gains:
      - {kp: 70, ki: 110, kd: 3}
      - {kp: 80, ki: 120, kd: 3.5}
      - {kp: 50, ki: 70, kd: 2.5}
"""


def test_description_without_a_schedule_has_none():
    assert RobotDescription.default().gain_schedule == ()


def test_gain_schedule_loads_in_si_and_in_order(tmp_path):
    robot = load_robot(_write(tmp_path, _default_text() + _SCHEDULE))
    assert [e.payload_class for e in robot.gain_schedule] == ["empty", "heavy"]
    assert [e.max_payload_g for e in robot.gain_schedule] == [0.0, 250.0]
    shoulder = robot.gain_schedule[0].gains[1]
    assert (shoulder.kp, shoulder.ki, shoulder.kd) == (61.0, 101.0, 3.1)


@pytest.mark.parametrize(
    ("old", "new", "field", "message"),
    [
        ("max_payload_g: 250", "max_payload_g: 0", "gain_schedule[1].max_payload_g", "above"),
        ("payload_class: heavy", "payload_class: empty", "gain_schedule[1].payload_class",
         "duplicate"),
        ("{kp: 80, ki: 120, kd: 3.5}", "{kp: -80, ki: 120, kd: 3.5}",
         "gain_schedule[1].gains[1].kp", ">= 0"),
        ("{kp: 80, ki: 120, kd: 3.5}", "{kp: 80, ki: 120}", "gain_schedule[1].gains[1]",
         "missing field 'kd'"),
        ("{kp: 80, ki: 120, kd: 3.5}", "{kp: 80, ki: 120, kd: 3.5, kf: 1}",
         "gain_schedule[1].gains[1].kf", "unknown field"),
        ("      - {kp: 50, ki: 70, kd: 2.5}\n", "", "gain_schedule[1].gains",
         "list of 3 gain sets"),
        ("max_payload_g: 250", "max_payload_g: lots", "gain_schedule[1].max_payload_g",
         "number"),
        ("    max_payload_g: 250\n", "    max_payload_g: 250\n    colour: red\n",
         "gain_schedule[1].colour", "unknown field"),
    ],
)  # fmt: skip
def test_bad_gain_schedule_names_file_line_and_field(tmp_path, old, new, field, message):
    schedule = _SCHEDULE.replace(old, new, 1)
    assert schedule != _SCHEDULE
    text = _default_text() + schedule
    path = _write(tmp_path, text)
    with pytest.raises(RobotDescriptionError) as error:
        load_robot(path)
    text_error = str(error.value)
    assert f"{path}:" in text_error
    line = int(text_error.split(":")[1])
    assert line > len(_default_text().splitlines())  # points into the schedule, not the top
    assert f"{field}: " in text_error
    assert message in text_error


def test_empty_gain_schedule_is_an_error(tmp_path):
    with pytest.raises(RobotDescriptionError, match="gain_schedule: expected a non-empty list"):
        load_robot(_write(tmp_path, _default_text() + "gain_schedule: []\n"))


_leaf = (
    st.none()
    | st.booleans()
    | st.integers(-5, 500)
    | st.floats(allow_nan=True)
    | st.text(max_size=4)
)
_value = st.recursive(
    _leaf,
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(["payload_class", "max_payload_g", "gains", "kp", "ki", "kd", "x"]),
            inner,
            max_size=4,
        )
    ),
    max_leaves=20,
)


@settings(max_examples=100, deadline=None)
@given(schedule=_value)
def test_any_gain_schedule_value_loads_or_names_the_field(schedule):
    text = _default_text() + yaml.safe_dump({"gain_schedule": schedule})
    data, locations = parse_yaml(text, "fuzz.yaml")
    try:
        robot = parse_robot(data, locations)
    except RobotDescriptionError as error:
        assert str(error).startswith("fuzz.yaml:")
        assert "gain_schedule" in str(error)
    else:
        assert all(len(e.gains) == 3 for e in robot.gain_schedule)


def test_a_misspelt_joint_field_is_named_not_ignored(tmp_path):
    text = _default_text().replace(
        "    max_accel_rad_s2: 8.0\n", "    max_accel_rad_s2: 8.0\n    max_accel: 3\n", 1
    )
    with pytest.raises(RobotDescriptionError, match=r"joints\[0\]\.max_accel: unknown field"):
        load_robot(_write(tmp_path, text))
    text = _default_text().replace("alpha_deg: 90.0}", "alpha_deg: 90.0, alfa: 1}")
    with pytest.raises(RobotDescriptionError, match=r"joints\[0\]\.dh\.alfa: unknown field"):
        load_robot(_write(tmp_path, text))


# --------------------------------------------------------- the arm's drive (issue 18, item 3)
def test_servo_drive_is_derived_at_the_joint():
    robot = RobotDescription.default()
    shoulder = robot.joints[1]
    assert shoulder.gear.ratio == pytest.approx(84 / 36)
    volts = robot.drive.supply_v / shoulder.servo.rated_v
    assert shoulder.stall_torque_nm == pytest.approx(2.94 * volts * 84 / 36)
    assert shoulder.no_load_speed_rad_s == pytest.approx(8.06 * volts * 36 / 84)
    # The back-EMF damping is what makes the motor a speed source: about 2 N·m·s/rad here.
    assert shoulder.back_emf_damping_nm_s_rad == pytest.approx(
        shoulder.stall_torque_nm / shoulder.no_load_speed_rad_s
    )
    assert robot.drive.pulse_clamp_us == (1300.0, 1700.0)
    assert [j.load_cell.offset_counts for j in robot.joints] == [2285.0, 1640.0, 2330.0]
    assert robot.joints[0].load_cell.scale_nm_per_count == pytest.approx(1 / 178.5, rel=1e-4)
    assert robot.gripper.feedback == "none" and robot.calibration is None
    for joint in robot.joints:
        assert joint.end_stops_rad[0] <= joint.lower_rad < joint.upper_rad <= joint.end_stops_rad[1]


def test_every_physical_value_says_where_it_comes_from():
    """Each joint's physical fields carry a source comment on their line or the line above."""
    lines = _default_text().splitlines()
    sources = ("course", "team", "datasheet", "assumed", "CAD", "same servo")
    physical = ("servo:", "gear:", "rotor_inertia", "friction", "load_cell:", "end_stops_deg",
                "link_mass_kg", "supply_v", "pulse", "travel_time_s", "max_opening_m")  # fmt: skip
    for i, line in enumerate(lines):
        if line.lstrip().startswith(physical):
            context = " ".join(lines[max(0, i - 3) : i + 1])
            assert any(s in context for s in sources), f"line {i + 1} has no source: {line}"


@pytest.mark.parametrize(
    ("old", "new", "field", "message"),
    [
        ("motor_polarity: 1 ", "motor_polarity: 0 ", "joints[0].motor_polarity", "1 or -1"),
        ("encoder_polarity: 1 ", "encoder_polarity: true ", "joints[0].encoder_polarity",
         "1 or -1"),
        ("end_stops_deg: [-20.0, 140.0]", "end_stops_deg: [-10.0, 140.0]",
         "joints[1].end_stops_deg", "beyond the limits"),
        ("deadband_us: 8.0", "deadband_us: 250.0", "joints[0].servo.deadband_us",
         "below full_drive_us"),
        ("stall_torque_nm: 2.94", "stall_torque_nm: -1", "joints[0].servo.stall_torque_nm", "> 0"),
        ("full_drive_us: 200.0}", "full_drive_us: 200.0, kv: 3}", "joints[0].servo.kv",
         "unknown field"),
        ("gear: {servo_teeth: 36,", "gear: {servo_teeth: 0,", "joints[0].gear.servo_teeth",
         ">= 1"),
        ("pulse_clamp_us: [1300.0, 1700.0]", "pulse_clamp_us: [1500.0, 1700.0]",
         "drive.pulse_clamp_us", "low < stop_pulse_us"),
        ("  supply_v: 8.4", "  supply_v: 0", "drive.supply_v", "> 0"),
        ("open_pulse_us: 2000.0", "open_pulse_us: 6000.0", "gripper.open_pulse_us", "shorter"),
        ("  feedback: none\n", "  feedback: camera\n", "gripper.feedback", "opening_sensor"),
        ("noise_counts: 2.0}", "noise_counts: 2.0, drift: 1}", "joints[0].load_cell.drift",
         "unknown field"),
    ],
)  # fmt: skip
def test_bad_drive_values_name_file_line_and_field(tmp_path, old, new, field, message):
    text = _default_text().replace(old, new, 1)
    assert text != _default_text()
    path = _write(tmp_path, text)
    with pytest.raises(RobotDescriptionError) as error:
        load_robot(path)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if new.strip() in t)
    assert f"{path}:{line}:" in str(error.value)
    assert f"{field}: " in str(error.value) and message in str(error.value)


def test_a_written_calibration_loads_and_a_bad_one_is_named(tmp_path):
    good = "calibration:\n  home_offset_ticks: [1234, 567.5, 4000]\n  date: 2026-12-15\n"
    robot = load_robot(_write(tmp_path, _default_text() + good))
    assert robot.calibration.home_offset_ticks == (1234.0, 567.5, 4000.0)
    assert robot.calibration.date == "2026-12-15"
    bad = good.replace("4000", "4096")
    with pytest.raises(RobotDescriptionError, match=r"calibration.home_offset_ticks\[2\]"):
        load_robot(_write(tmp_path, _default_text() + bad))
    undated = good.replace("2026-12-15", "")
    with pytest.raises(RobotDescriptionError, match=r"calibration.date: expected a date"):
        load_robot(_write(tmp_path, _default_text() + undated))


_TEXT = _default_text()


@settings(max_examples=200, deadline=None)
@given(at=st.integers(0, len(_TEXT) - 1), char=st.sampled_from(list("0-9.x:[]{}, \n-#")))
def test_any_one_character_corruption_loads_or_names_file_and_line(at, char):
    """A typo anywhere (drive, servo, gear, polarity...) gives a description or a located error."""
    text = _TEXT[:at] + char + _TEXT[at + 1 :]
    try:
        data, locations = parse_yaml(text, "fuzz.yaml")
        robot = parse_robot(data, locations)
    except (RobotDescriptionError, ValueError) as error:
        assert str(error).startswith("fuzz.yaml")
    else:
        for joint in robot.joints:
            assert joint.stall_torque_nm > 0 and joint.no_load_speed_rad_s > 0
            assert joint.motor_polarity in (1, -1) and joint.encoder_polarity in (1, -1)
