"""YAML with positions: every value's file:line:col, and only YamlSyntaxError on bad text."""

from hypothesis import given
from hypothesis import strategies as st

from arborist.yamlsource import YamlSyntaxError, parse_yaml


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
