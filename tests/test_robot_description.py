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
    text = _default_text().replace("max_torque_nm: 2.0", "max_torque_nm: strong")
    path = _write(tmp_path, text)
    with pytest.raises(RobotDescriptionError) as error:
        load_robot(path)
    message = str(error.value)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "strong" in t)
    assert f"{path}:{line}:" in message
    assert "joints[2].max_torque_nm" in message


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
        "    max_torque_nm: 2.0\n", "    max_torque_nm: 2.0\n    max_torq: 3\n"
    )
    with pytest.raises(RobotDescriptionError, match=r"joints\[2\]\.max_torq: unknown field"):
        load_robot(_write(tmp_path, text))
    text = _default_text().replace("alpha_deg: 90.0}", "alpha_deg: 90.0, alfa: 1}")
    with pytest.raises(RobotDescriptionError, match=r"joints\[0\]\.dh\.alfa: unknown field"):
        load_robot(_write(tmp_path, text))
