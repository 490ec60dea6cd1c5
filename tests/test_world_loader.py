"""World files: the shipped worlds, seeded placement, and errors that name file:line:col."""

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arborist.kinematics import Arm
from arborist.world import (
    WORLDS_DIR,
    Region,
    WorldError,
    load_world,
    place_objects,
    world_from_text,
)
from arborist.world.model import WorldObject

DEFAULT_TEXT = (WORLDS_DIR / "default.yaml").read_text()
MARK = re.compile(r"^<fuzz>:\d+:\d+: ")


def test_default_world_has_three_colours_by_two_weights_and_six_reachable_bins():
    world = load_world(WORLDS_DIR / "default.yaml")
    kinds = {(o.colour, "heavy" if o.mass_kg > 0.1 else "light") for o in world.objects}
    assert kinds == {(c, w) for c in ("yellow", "green", "blue") for w in ("light", "heavy")}
    for obj in world.objects:
        grams = obj.mass_kg * 1000
        assert 30 <= grams <= 60 or 150 <= grams <= 250
        assert obj.size_m <= 0.05 and obj.shape in ("cube", "cylinder")
    arm = Arm.default()
    assert len(world.bins) == 6
    for bin_ in world.bins:
        assert not world.workspace.contains(bin_.position_m, -max(bin_.size_m) / 2)
        arm.ik(bin_.drop_point_m)  # raises UnreachableError if the arm cannot drop there
    assert {(b.colour, b.weight) for b in world.bins} == kinds


@pytest.mark.parametrize("seed", range(8))
def test_placement_is_seeded_spaced_and_reachable(seed):
    world = load_world(WORLDS_DIR / "default.yaml", seed=seed)
    again = load_world(WORLDS_DIR / "default.yaml", seed=seed)
    assert [o.position_m.tolist() for o in world.objects] == [
        o.position_m.tolist() for o in again.objects
    ]
    arm = Arm.default()
    points = np.array([o.position_m for o in world.objects])
    gaps = np.linalg.norm(points[:, None] - points[None], axis=2) + np.eye(len(points))
    assert gaps.min() >= 0.05
    for obj in world.objects:
        assert world.workspace.contains(obj.position_m, obj.radius_m)
        arm.ik(obj.grasp_point_m)


def test_different_seeds_give_different_layouts():
    a = load_world(WORLDS_DIR / "default.yaml", seed=1).objects[0].position_m
    b = load_world(WORLDS_DIR / "default.yaml", seed=2).objects[0].position_m
    assert not np.allclose(a, b)


def test_impossible_placement_is_an_error_that_changes_nothing():
    objects = [WorldObject(f"o{i}", "blue", 0.04, "cube", 0.03, 0.03, (0.0, 0.0)) for i in range(9)]
    with pytest.raises(WorldError, match="cannot place 9 objects"):
        place_objects(
            objects, Region((0.15, 0.25), (-0.05, 0.05)), seed=0, reachable=lambda p: True
        )
    assert all(np.array_equal(o.position_m, [0.0, 0.0]) for o in objects)


def test_shipped_empty_and_moving_worlds():
    assert load_world(WORLDS_DIR / "empty.yaml").objects == []
    moving = load_world(WORLDS_DIR / "moving.yaml")
    assert all(o.moving for o in moving.objects)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("mass_g: 40", "mass_g: -4"), r":11:\d+: objects\[0\]\.mass_g: must be > 0"),
        (("shape: cube", "shape: cone"), r":11:\d+: objects\[0\]\.shape: expected one of"),
        (("\nworkspace:", "\nworkplace:"), r":8:\d+: workplace: unknown field"),
        (
            ("size_m: 0.03,", "size_m: 0.08,"),
            r":11:\d+: objects\[0\]\.size_m: .*wider than the gripper",
        ),
        (("name: yellow-heavy", "name: yellow-light"), r":12:\d+: objects\[1\]\.name: duplicate"),
        (("x_m: [0.12, 0.26]", "x_m: [0.26, 0.12]"), r":8:\d+: workspace\.x_m: low"),
        (
            ("colour: yellow, mass", "colour: 7, mass"),
            r":11:\d+: objects\[0\]\.colour: expected non-empty text",
        ),
    ],
)
def test_errors_name_file_line_column_and_field(edit, message):
    text = DEFAULT_TEXT.replace(*edit, 1)
    assert text != DEFAULT_TEXT
    with pytest.raises(WorldError, match="^<w>" + message):
        world_from_text(text, "<w>")


def test_unreachable_fixed_object_is_reported():
    text = """workspace: {x_m: [0.0, 0.6], y_m: [-0.3, 0.3]}
objects:
  - {colour: blue, mass_g: 40, size_m: 0.03, height_m: 0.03, position_m: [0.55, 0.0]}
"""
    with pytest.raises(
        WorldError, match=r"^<w>:3:\d+: objects\[0\]\.position_m: the arm cannot reach"
    ):
        world_from_text(text, "<w>")


def _check(text: str) -> None:
    try:
        world_from_text(text, "<fuzz>", reachable=lambda p: True)
    except WorldError as error:
        assert MARK.match(str(error)), str(error)


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, len(DEFAULT_TEXT)))
def test_truncated_world_files_give_world_errors_only(cut):
    _check(DEFAULT_TEXT[:cut])


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, len(DEFAULT_TEXT) - 1), st.sampled_from(list("{}[]:,-'\"#&*!|>%@` \n\t0x.")))
def test_corrupted_world_files_give_world_errors_only(position, char):
    _check(DEFAULT_TEXT[:position] + char + DEFAULT_TEXT[position + 1 :])


@given(st.text(max_size=200))
def test_random_text_gives_world_errors_only(text):
    _check(text)


yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


@given(
    st.dictionaries(
        st.sampled_from(
            ["name", "table", "workspace", "objects", "bins", "checkerboard", "placement"]
        ),
        yaml_values,
        max_size=5,
    )
)
def test_random_structures_give_world_errors_only(data):
    import yaml

    _check(yaml.safe_dump(data))
