"""The gain schedule: picking an entry by mass, sending it, and storing it in a description file."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist.drivers import connect
from arborist.drivers.homing import connect_homed
from arborist.robot import (
    Gains,
    GainScheduleEntry,
    RobotDescription,
    builtin_robot_path,
    load_robot,
)
from arborist.tuning import (
    GainScheduleError,
    PayloadClass,
    apply_for_payload,
    parse_classes,
    schedule_of,
    select_entry,
    write_schedule,
)

ENTRIES = (
    GainScheduleEntry("empty", 0.0, (Gains(60, 100, 3), Gains(61, 101, 3.1), Gains(40, 60, 2))),
    GainScheduleEntry("light", 100.0, (Gains(65, 105, 3), Gains(70, 110, 3.2), Gains(45, 65, 2))),
    GainScheduleEntry("heavy", 250.0, (Gains(70, 110, 3), Gains(80, 120, 3.5), Gains(50, 70, 3))),
)


@pytest.fixture
def scheduled(tmp_path):
    """A copy of the shipped description with ENTRIES as its schedule."""
    return write_schedule(builtin_robot_path(), ENTRIES, tmp_path / "arm.yaml")


@pytest.mark.parametrize(
    ("mass_g", "name"),
    [(-3.0, "empty"), (0.0, "empty"), (0.5, "light"), (100.0, "light"), (100.01, "heavy"),
     (250.0, "heavy")],
)  # fmt: skip
def test_the_first_entry_covering_the_mass_is_selected(scheduled, mass_g, name):
    assert select_entry(scheduled, mass_g).payload_class == name


def test_a_mass_above_every_class_is_an_error_naming_it(scheduled):
    with pytest.raises(GainScheduleError, match=r"no entry covers 300 g.*'heavy'.*250 g"):
        select_entry(scheduled, 300.0)
    with pytest.raises(GainScheduleError, match="finite"):
        select_entry(scheduled, math.nan)


def test_without_a_schedule_the_joint_gains_are_the_one_entry():
    robot = RobotDescription.default()
    (entry,) = schedule_of(robot)
    assert entry.payload_class == "default"
    assert entry.gains == tuple(j.gains for j in robot.joints)
    assert select_entry(robot, 1e6) is not None


def _sent_gains(robot):
    return [c.args for c in robot.commands if c.name == "set_gains"]


def test_apply_for_payload_sends_the_entry_gains_once(scheduled):
    with connect("mock", robot=scheduled) as robot:
        assert apply_for_payload(robot, 180.0) == "heavy"
        sent = _sent_gains(robot)
        assert sent == [{"kp": (70.0, 80.0, 50.0), "ki": (110.0, 120.0, 70.0),
                         "kd": (3.0, 3.5, 3.0)}]  # fmt: skip
        assert apply_for_payload(robot, 200.0) == "heavy"  # same class: nothing new to send
        assert len(_sent_gains(robot)) == 1
        assert apply_for_payload(robot, 40.0) == "light"
        assert _sent_gains(robot)[-1]["kp"] == (65.0, 70.0, 45.0)
        np.testing.assert_array_equal(robot.kd, [3.0, 3.2, 2.0])


def test_apply_for_payload_sends_nothing_for_an_uncovered_mass(scheduled):
    with connect("mock", robot=scheduled) as robot:
        before = list(robot.commands)
        with pytest.raises(GainScheduleError):
            apply_for_payload(robot, 1000.0)
        assert list(robot.commands) == before


def test_apply_for_payload_reaches_the_simulated_firmware(scheduled):
    # The simulator is built from the copy, schedule and all; the driver checks that the
    # firmware's pid_config reply echoes the gains sent.
    with connect_homed("sim", robot=scheduled) as robot:
        assert apply_for_payload(robot, 50.0) == "light"
        np.testing.assert_array_equal(robot.kp, [65.0, 70.0, 45.0])
        assert [c.name for c in robot.commands][-1] == "set_gains"


def test_write_schedule_round_trips_and_keeps_the_rest_of_the_file(tmp_path, scheduled):
    assert scheduled.gain_schedule == ENTRIES
    text = (tmp_path / "arm.yaml").read_text()
    original = builtin_robot_path().read_text()
    assert text.startswith(original)  # comments and fields untouched; the block is appended
    # Writing again replaces the block rather than adding a second one.
    fewer = ENTRIES[:2]
    again = write_schedule(tmp_path / "arm.yaml", fewer, tmp_path / "arm.yaml")
    assert again.gain_schedule == fewer
    new_text = (tmp_path / "arm.yaml").read_text()
    assert new_text.count("gain_schedule:") == 1
    assert new_text.startswith(original)
    assert load_robot(tmp_path / "arm.yaml").gain_schedule == fewer


def test_a_block_in_the_middle_of_a_file_is_replaced_in_place(tmp_path):
    original = builtin_robot_path().read_text()
    first = write_schedule(builtin_robot_path(), ENTRIES, tmp_path / "a.yaml")
    assert first.gain_schedule == ENTRIES
    text = (tmp_path / "a.yaml").read_text()
    head, block = text[: len(original)], text[len(original) :]
    middle = tmp_path / "b.yaml"
    marker = "# A safe pose above the table"
    middle.write_text(head.replace(marker, block.strip("\n") + "\n\n" + marker))
    out = write_schedule(middle, ENTRIES[:1], tmp_path / "c.yaml")
    assert out.gain_schedule == ENTRIES[:1]
    assert "home_deg" in (tmp_path / "c.yaml").read_text()


def test_write_schedule_refuses_the_shipped_description(tmp_path):
    before = builtin_robot_path().read_text()
    with pytest.raises(GainScheduleError, match="refusing to overwrite"):
        write_schedule(builtin_robot_path(), ENTRIES, builtin_robot_path())
    assert builtin_robot_path().read_text() == before


def test_a_schedule_that_does_not_fit_the_arm_writes_nothing(tmp_path):
    bad = (GainScheduleEntry("empty", 0.0, (Gains(1, 1, 1),) * 2),)
    with pytest.raises(GainScheduleError, match=r"gain_schedule\[0\].*2 gain sets for 3 joints"):
        write_schedule(builtin_robot_path(), bad, tmp_path / "arm.yaml")
    assert not (tmp_path / "arm.yaml").exists()
    with pytest.raises(GainScheduleError, match="cannot read"):
        write_schedule(tmp_path / "missing.yaml", ENTRIES, tmp_path / "arm.yaml")


gain = st.floats(0.0, 1000.0, allow_nan=False).map(lambda v: float(f"{v:.4g}"))


@settings(max_examples=25, deadline=None)
@given(
    bounds=st.lists(st.integers(0, 5000), min_size=1, max_size=4, unique=True).map(sorted),
    values=st.lists(st.tuples(gain, gain, gain), min_size=12, max_size=12),
)
def test_any_schedule_round_trips_through_the_file(tmp_path_factory, bounds, values):
    entries = tuple(
        GainScheduleEntry(
            f"class-{i}", float(b), tuple(Gains(*values[3 * i + k]) for k in range(3))
        )
        for i, b in enumerate(bounds)
    )
    path = tmp_path_factory.mktemp("schedule") / "arm.yaml"
    assert write_schedule(builtin_robot_path(), entries, path).gain_schedule == entries


def test_payload_classes_parse_and_are_checked():
    assert parse_classes("empty:0, light:100,heavy:250") == (
        PayloadClass("empty", 0.0),
        PayloadClass("light", 100.0),
        PayloadClass("heavy", 250.0),
    )
    for text, match in [
        ("empty", "NAME:MAX_GRAMS"),
        ("empty:zero", "not a number"),
        ("a:10,b:5", "increasing"),
        ("a:1,a:2", "unique"),
        ("a:-1", ">= 0"),
        ("9lives:3", "letters"),
    ]:
        with pytest.raises(GainScheduleError, match=match):
            parse_classes(text)
