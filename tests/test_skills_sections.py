"""The skills' mission sections (sorting, world, camera): every problem at its file:line:col."""

from __future__ import annotations

from pathlib import Path

import pytest
from arborist.plugins.sorting import SortingError, SortingRules, check_sorting
from hypothesis import given, settings
from hypothesis import strategies as st
from test_sort_mission import ROOT

from arborist.mission import ErrorCollector, default_registry, validate_mission
from arborist.yamlsource import parse_yaml

WORLD = (ROOT / "missions" / "worlds" / "default.yaml").as_posix()
CALIBRATION = (ROOT / "missions" / "cameras" / "sim_calibration.yaml").as_posix()
GOOD_RULES = """\
sorting:
  weight_classes_g: {light: [0, 100], heavy: [100, 1000]}
  rules:
    - {colour: yellow, weight: light, bin: bin-yellow-light}
    - {colour: blue, bin: bin-blue-heavy}
"""


def mission(tmp_path: Path, body: str, *, world: str = WORLD) -> Path:
    path = tmp_path / "m.yaml"
    path.write_text(f"device: mock\nworld: {world}\ncamera: {CALIBRATION}\n{body}tree: home\n")
    return path


def problems(path: Path) -> list[str]:
    _, issues = validate_mission(path, default_registry())
    return [str(i) for i in issues]


def test_good_rules_validate_and_choose_bins(tmp_path):
    assert problems(mission(tmp_path, GOOD_RULES)) == []
    data, _ = parse_yaml(GOOD_RULES, "x.yaml")
    rules = SortingRules.from_dict(data["sorting"])
    assert rules.bin_for("yellow", "light") == "bin-yellow-light"
    assert rules.bin_for("blue", "light") == rules.bin_for("blue", "heavy") == "bin-blue-heavy"
    with pytest.raises(SortingError, match="no sorting rule for a heavy yellow"):
        rules.bin_for("yellow", "heavy")
    with pytest.raises(SortingError, match="unknown colour 'red'"):
        rules.bin_for("red", "light")


def test_an_unknown_bin_is_named_at_its_line_with_a_suggestion(tmp_path):
    body = GOOD_RULES.replace("bin: bin-blue-heavy", "bin: bin-blue-hevy")
    (problem,) = problems(mission(tmp_path, body))
    assert problem.startswith(f"{tmp_path / 'm.yaml'}:8:")
    assert "unknown bin 'bin-blue-hevy' (did you mean 'bin-blue-heavy'?)" in problem


def test_overlapping_classes_unknown_colour_and_class_are_all_reported(tmp_path):
    body = (
        GOOD_RULES.replace("heavy: [100, 1000]", "heavy: [90, 1000]")
        .replace("colour: yellow", "colour: yelow")
        .replace("weight: light", "weight: medium")
    )
    found = problems(mission(tmp_path, body))
    assert len(found) == 3, found
    assert any(":5:" in p and "overlap" in p for p in found)
    assert any(":7:" in p and "unknown colour 'yelow' (did you mean 'yellow'?)" in p for p in found)
    assert any(":7:" in p and "unknown weight class 'medium'" in p for p in found)


def test_duplicate_rules_and_missing_fields(tmp_path):
    body = """\
sorting:
  weight_classes_g: {light: [0, 100]}
  rules:
    - {colour: blue, weight: light, bin: bin-blue-light}
    - {colour: blue, weight: light, bin: bin-blue-heavy}
    - {colour: green}
    - {colour: green, bin: bin-green-light, action: wave}
"""
    found = problems(mission(tmp_path, body))
    assert any(":8:" in p and "repeats rules[0]" in p for p in found), found
    assert any(":9:" in p and "needs a 'bin'" in p for p in found), found
    assert any(":10:" in p and "unknown rule field 'action'" in p for p in found), found


def test_a_bad_world_file_is_reported_at_the_mission_and_the_world(tmp_path):
    world = tmp_path / "w.yaml"
    world.write_text("workspace: {x_m: [0.12, 0.26], y_m: [-0.1, 0.1]}\nobjects: [{name: a}]\n")
    (problem,) = problems(mission(tmp_path, "", world=str(world)))
    assert problem.startswith(f"{tmp_path / 'm.yaml'}:2:8: world: {world}:2:")


def test_a_bad_fault_is_reported_with_its_field(tmp_path):
    world = tmp_path / "w.yaml"
    text = Path(WORLD).read_text() + "faults:\n  - {object: nobody, kind: slip}\n"
    world.write_text(text)
    (problem,) = problems(mission(tmp_path, "", world=str(world)))
    assert f"{world}:" in problem and "faults[0].object: no object 'nobody'" in problem


def test_camera_section_errors(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text(
        f"device: mock\nworld: {WORLD}\n"
        "camera: {source: sim, calibration: nowhere.yaml, colours: {pink: {hue: [1, 2]}}}\n"
        "tree: home\n"
    )
    found = problems(path)
    assert any(":3:" in p and "calibration" in p and "nowhere.yaml" in p for p in found), found
    assert any(":3:" in p and "unknown field(s) ['hue']" in p for p in found), found


_values = st.recursive(
    st.none() | st.booleans() | st.integers(-5, 2000) | st.floats(allow_nan=True)
    | st.sampled_from(["yellow", "light", "heavy", "bin-a", "rules", ""]),
    lambda inner: st.lists(inner, max_size=4)
    | st.dictionaries(st.sampled_from(["colour", "weight", "bin", "rules", "weight_classes_g",
                                       "light", "x"]), inner, max_size=4),
    max_leaves=20,
)  # fmt: skip


@settings(max_examples=150, deadline=None)
@given(_values)
def test_the_sorting_validator_never_raises(value):
    collector = ErrorCollector()
    _, locations = parse_yaml("sorting: 1\n", "fuzz.yaml")
    check_sorting(value, collector.scope(locations, ("sorting",), Path(".")))
    if not isinstance(value, dict):
        assert collector.issues


@settings(max_examples=100, deadline=None)
@given(
    st.floats(1.0, 500.0),
    st.floats(0.0, 2000.0),
    st.sampled_from(["yellow", "green", "blue"]),
)
def test_rules_choose_the_bin_of_the_class_that_holds_the_mass(split_g, mass_g, colour):
    rules = SortingRules.from_dict(
        {
            "weight_classes_g": {"light": [0, split_g], "heavy": [split_g, 2000.0001]},
            "rules": [
                {"colour": c, "weight": w, "bin": f"bin-{c}-{w}"}
                for c in ("yellow", "green", "blue")
                for w in ("light", "heavy")
            ],
        }
    )
    weight_class = rules.weight_class(mass_g)
    assert weight_class == ("light" if mass_g < split_g else "heavy")
    assert rules.bin_for(colour, weight_class) == f"bin-{colour}-{weight_class}"
