"""YAML with positions: every value's file:line:col, and only YamlSyntaxError on bad text."""

import math

import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from arborist.yamlsource import (
    FINITE_NUMBER_MESSAGES,
    FieldReader,
    YamlSyntaxError,
    number_text_hint,
    parse_yaml,
)


def test_marks_point_at_values():
    data, where = parse_yaml("robot: rbe3001\njoints:\n  - name: base\n    d_m: 0.135\n", "m.yaml")
    assert data["joints"][0]["d_m"] == 0.135
    assert str(where.of(("joints", 0, "d_m"))) == "m.yaml:4:10"
    assert str(where.of(("joints", 0, "missing"))) == "m.yaml:3:5"


def test_duplicate_keys_are_errors():
    try:
        parse_yaml("a: 1\na: 2\n", "d.yaml")
    except YamlSyntaxError as error:
        assert "d.yaml:2:1" in str(error) and "duplicate key 'a'" in str(error)
    else:
        raise AssertionError("duplicate key accepted")


@given(st.text(max_size=200))
def test_any_text_parses_or_gives_a_positioned_error(text):
    try:
        parse_yaml(text, "fuzz.yaml")
    except YamlSyntaxError as error:
        assert str(error).startswith("fuzz.yaml:")


@given(st.sampled_from(["a: &x [*x]", "a: !!python/object {b: 1}", "a: \x00", "{[1]: 2}"]))
def test_hostile_documents_are_refused(text):
    try:
        parse_yaml(text, "bad.yaml")
    except YamlSyntaxError:
        return
    raise AssertionError(f"accepted {text!r}")


class ArmFileError(ValueError):
    """Stands for a loader's own error class (RobotDescriptionError, WorldError, ...)."""


def _reader(text: str, **kwargs) -> tuple[dict, FieldReader[ArmFileError]]:
    data, locations = parse_yaml(text, "arm.yaml")
    return data, FieldReader(locations, ArmFileError, **kwargs)


def test_field_errors_are_the_callers_class_and_point_at_the_value():
    data, reader = _reader("joint:\n  torque_nm: strong\n  com_m: [0.1, x, 0.3]\n")
    joint = data["joint"]
    with pytest.raises(ArmFileError) as error:
        reader.number(joint, ("joint",), "torque_nm")
    assert str(error.value) == "arm.yaml:2:14: joint.torque_nm: expected a number, got 'strong'"
    with pytest.raises(
        ArmFileError, match=r"^arm\.yaml:3:16: joint\.com_m\[1\]: expected a number"
    ):
        reader.vector(joint, ("joint",), "com_m", 3)
    with pytest.raises(ArmFileError, match=r"^arm\.yaml:2:3: joint: missing field 'mass_kg'$"):
        reader.number(joint, ("joint",), "mass_kg")
    with pytest.raises(ArmFileError, match=r"joint\.com_m: expected a list of 2 numbers"):
        reader.vector(joint, ("joint",), "com_m", 2)


def test_absent_fields_give_the_default_unchecked():
    data, reader = _reader("name: arm\n")
    assert reader.number(data, (), "mass_kg", positive=True, default=None) is None
    assert reader.text(data, (), "colour", None) is None
    assert reader.vector(data, (), "com_m", 3, (0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    assert reader.integer(data, (), "ticks", minimum=16, default=4096) == 4096
    assert reader.text(data, (), "name") == "arm"


def test_bounds_wholes_text_and_unknown_fields():
    data, reader = _reader("a: 0\nb: -1\nc: 4.0\nd: 4.5\ne: '  '\nf: true\n")
    with pytest.raises(ArmFileError, match=r"a: must be > 0, got 0\.0$"):
        reader.number(data, (), "a", positive=True)
    with pytest.raises(ArmFileError, match=r"b: must be >= 0\.0, got -1\.0$"):
        reader.number(data, (), "b", minimum=0.0)
    assert reader.whole(data, (), "c") == 4
    with pytest.raises(ArmFileError, match=r"c: expected a whole number, got 4\.0$"):
        reader.integer(data, (), "c")
    with pytest.raises(ArmFileError, match=r"d: expected a whole number, got 4\.5$"):
        reader.whole(data, (), "d")
    with pytest.raises(ArmFileError, match="e: expected non-empty text"):
        reader.text(data, (), "e")
    with pytest.raises(ArmFileError, match="f: expected a number, got True"):
        reader.number(data, (), "f")
    with pytest.raises(
        ArmFileError, match=r"arm\.yaml:1:1: z: unknown field; expected one of a, b"
    ):
        reader.mapping({"a": 1, "z": 2}, (), {"b", "a"})
    with pytest.raises(ArmFileError, match=r"\(top level\): expected a mapping, got list"):
        reader.get([1], (), "a")


def test_finite_number_wording_quotes_the_value_as_written():
    data, reader = _reader("a: 0\nb: .inf\n", messages=FINITE_NUMBER_MESSAGES)
    with pytest.raises(ArmFileError, match=r"a: must be > 0, got 0$"):
        reader.number(data, (), "a", positive=True)
    with pytest.raises(ArmFileError, match=r"b: expected a finite number, got inf$"):
        reader.number(data, (), "b")


_scalars = st.one_of(
    st.floats(),
    st.integers(-(10**12), 10**12),
    st.booleans(),
    st.none(),
    st.text(max_size=10),
    st.lists(st.integers(), max_size=2),
)


@given(_scalars, st.booleans())
def test_number_accepts_exactly_the_finite_numbers(value, positive):
    data, reader = _reader(yaml.safe_dump({"rig": {"x": value}}))
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (not positive or value > 0)
    try:
        result = reader.number(data["rig"], ("rig",), "x", positive=positive)
    except ArmFileError as error:
        assert not ok
        assert str(error).startswith(f"{reader.locations.of(('rig', 'x'))}: rig.x: ")
    else:
        assert ok and result == float(value) and isinstance(result, float)


def test_an_integer_too_large_for_a_float_is_a_field_error():
    from arborist.robot import RobotDescriptionError, builtin_robot_path, load_robot

    text = (
        builtin_robot_path()
        .read_text()
        .replace("link_mass_kg: 0.20", "link_mass_kg: 9" + "9" * 400)
    )
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as handle:
        handle.write(text)
    try:
        load_robot(handle.name)
    except RobotDescriptionError as error:
        assert "joints[2].link_mass_kg" in str(error) and "finite" in str(error)
    else:
        raise AssertionError("a 401-digit link mass was accepted")


@given(
    st.sampled_from(["", "-", "+"]),
    st.integers(0, 999),
    st.sampled_from(["", ".", ".5", ".25"]),
    st.sampled_from(["e", "E"]),
    st.sampled_from(["", "-", "+"]),
    st.integers(0, 30),
)
def test_exponent_text_yaml_reads_as_text_gets_a_spelling_it_reads_as_the_number(
    sign, whole, fraction, e, exponent_sign, exponent
):
    text = f"{sign}{whole}{fraction}{e}{exponent_sign}{exponent}"
    value = yaml.safe_load(text)
    hint = number_text_hint(value)
    if isinstance(value, float):
        assert hint == ""  # YAML read it as the number: nothing to say
        return
    assert value == text and hint.startswith(f" (YAML reads {text} as text: write ")
    suggested = hint.removeprefix(f" (YAML reads {text} as text: write ").removesuffix(")")
    assert yaml.safe_load(suggested) == pytest.approx(float(text))


def test_a_mission_number_in_exponent_form_says_how_to_write_it():
    from arborist.behaviours.params import check_type

    assert number_text_hint("1e-3") == " (YAML reads 1e-3 as text: write 1.0e-3)"
    assert check_type(float, "1e-3")[1] == (
        "expected a number, got str '1e-3' (YAML reads 1e-3 as text: write 1.0e-3)"
    )
    for not_a_number in ("e3", "1e", "fast", 1e-3, None):
        assert number_text_hint(not_a_number) == ""
