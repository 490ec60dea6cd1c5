"""The arm model the live view draws: DH frames, link solids, CAD mesh entries."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from arborist.robot import RobotDescription, load_robot
from arborist.view.arm_model import (
    ArmModelError,
    arm_pieces,
    dh_frames,
    gripper_pieces,
    load_link_meshes,
    segment_transform,
)

ROBOT = RobotDescription.default()
angles = st.tuples(
    *(st.floats(j.lower_rad, j.upper_rad, allow_nan=False) for j in ROBOT.joints)
).map(np.array)


@given(angles)
def test_frame_origins_are_the_kinematics_joint_positions(q):
    import arborist.kinematics as kinematics

    expected = kinematics.Arm.default().joint_positions(q)
    np.testing.assert_allclose(dh_frames(ROBOT, q)[:, :3, 3], expected, atol=1e-12)


def test_frames_are_vectorised_over_leading_axes():
    q = np.random.default_rng(1).uniform(-1, 1, (4, 5, 3))
    batch = dh_frames(ROBOT, q)
    assert batch.shape == (4, 5, 4, 4, 4)
    np.testing.assert_allclose(batch[2, 3], dh_frames(ROBOT, q[2, 3]))


def test_wrong_joint_count_is_rejected():
    with pytest.raises(ValueError, match="3 joint angles"):
        dh_frames(ROBOT, [0.0, 0.0])


@given(angles)
def test_each_link_box_spans_from_its_joint_to_the_next(q):
    """The `a` solid of link i ends at frame i and starts at frame i-1's offset point."""
    frames = dh_frames(ROBOT, q)
    for piece in arm_pieces(ROBOT):
        if not piece.name.endswith("_a"):
            continue
        pose = frames[piece.frame] @ piece.offset
        half = np.array([piece.size_m[0] / 2, 0.0, 0.0, 1.0])
        far_end = (pose @ half)[:3]
        np.testing.assert_allclose(far_end, frames[piece.frame][:3, 3], atol=1e-12)
        length = piece.size_m[0]
        joint = ROBOT.joints[piece.frame - 1]
        assert length == pytest.approx(abs(joint.a_m))


def test_the_model_has_solids_for_every_dh_length():
    names = {p.name for p in arm_pieces(ROBOT)}
    assert {"base_plate", "link_1_d", "link_2_a", "link_3_a", "hub_1", "hub_2"} <= names


@given(
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1, allow_nan=False), min_size=3, max_size=3),
)
@example(a=[0.0, 0.0, 1e-05], b=[0.0, -1.0, 0.0])  # almost exactly along -y
def test_segment_transform_puts_the_y_axis_on_the_segment(a, b):
    a, b = np.array(a), np.array(b)
    length = np.linalg.norm(b - a)
    pose = segment_transform(a, b)
    np.testing.assert_allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-9)
    np.testing.assert_allclose(pose[:3, 3], (a + b) / 2, atol=1e-12)
    if length > 1e-6:
        tip = pose @ np.array([0.0, length / 2, 0.0, 1.0])
        np.testing.assert_allclose(tip[:3], b, atol=1e-9)


@given(st.floats(0.0, 1.0))
def test_gripper_jaws_open_to_the_described_gap(opening):
    parts = {name: (size, pose) for name, size, pose in gripper_pieces(ROBOT, opening)}
    (size_a, pose_a), (_, pose_b) = parts["finger_a"], parts["finger_b"]
    gap = pose_a[2, 3] - pose_b[2, 3] - size_a[2]
    assert gap == pytest.approx(opening * ROBOT.gripper.max_opening_m, abs=1e-12)


def _binary_stl(path: Path) -> None:
    triangle = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0)
    path.write_bytes(b"\0" * 80 + struct.pack("<I", 1) + triangle)


def _description_with(tmp_path: Path, mesh_yaml: str) -> RobotDescription:
    text = Path(ROBOT.source).read_text()
    marker = "  - name: shoulder\n"
    assert marker in text
    text = text.replace(marker, marker + mesh_yaml)
    path = tmp_path / "arm.yaml"
    path.write_text(text)
    return load_robot(path)


def test_a_joint_mesh_replaces_its_link_solids(tmp_path):
    (tmp_path / "meshes").mkdir()
    _binary_stl(tmp_path / "meshes" / "upper.stl")
    description = _description_with(
        tmp_path,
        "    mesh: {file: meshes/upper.stl, scale: 0.001, rpy_deg: [0, 0, 90],"
        " colour: [1, 0, 0]}\n",
    )
    meshes = load_link_meshes(description)
    assert set(meshes) == {1}
    assert meshes[1].path == tmp_path / "meshes" / "upper.stl"
    assert meshes[1].scale == 0.001
    pieces = {p.name: p for p in arm_pieces(description, meshes)}
    assert "link_2_mesh" in pieces and "link_2_a" not in pieces
    np.testing.assert_allclose(np.linalg.det(pieces["link_2_mesh"].offset[:3, :3]), 1e-9)


def test_the_shipped_description_has_no_meshes():
    assert load_link_meshes(ROBOT) == {}


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        ("    mesh: meshes/missing.stl\n", "mesh file not found"),
        ("    mesh: meshes/arm.step\n", "unsupported mesh format '.step'"),
        ("    mesh: {file: meshes/upper.stl, scale: -1}\n", "scale: must be > 0"),
        ("    mesh: {file: meshes/upper.stl, origin_m: [0, 0]}\n", "expected a list of 3"),
        ("    mesh: {file: meshes/upper.stl, colour: [2, 0, 0]}\n", "components must be in 0..1"),
        ("    mesh: {file: meshes/upper.stl, size: 3}\n", "unknown field"),
        ("    mesh: 42\n", "expected a file path or a mapping"),
    ],
)
def test_bad_mesh_entries_name_file_line_and_field(tmp_path, entry, message):
    (tmp_path / "meshes").mkdir()
    _binary_stl(tmp_path / "meshes" / "upper.stl")
    description = _description_with(tmp_path, entry)
    with pytest.raises(ArmModelError) as error:
        load_link_meshes(description)
    text = str(error.value)
    assert message in text
    line = Path(description.source).read_text().splitlines().index(entry.rstrip("\n")) + 1
    assert f"arm.yaml:{line}:" in text
    assert "joints[1].mesh" in text


yaml_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=10), c, max_size=4),
    max_leaves=12,
)


@given(yaml_values)
def test_any_mesh_entry_is_accepted_or_an_arm_model_error(entry):
    from arborist.view.arm_model import parse_link_meshes
    from arborist.yamlsource import Locations

    data = {"joints": [{"name": "base", "mesh": entry}]}
    try:
        meshes = parse_link_meshes(data, Locations("arm.yaml"), Path("/nonexistent"))
    except ArmModelError as error:
        assert str(error).startswith("arm.yaml:")
    else:
        raise AssertionError(f"no file can exist under /nonexistent, yet {meshes} was accepted")
