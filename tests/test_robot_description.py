"""The robot description: the default file loads, and malformed files name the field."""

import math
import textwrap

import numpy as np
import pytest

from arborist.robot import RobotDescription, RobotDescriptionError, builtin_robot_path, load_robot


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
