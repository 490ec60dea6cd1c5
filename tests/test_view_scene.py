"""The scene sends meshcat only what changed: arm frames, node colours, objects, markers."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.robot import RobotDescription
from arborist.view.arm_model import dh_frames
from arborist.view.backend import RecordingSink
from arborist.view.colours import STATUS_COLOURS
from arborist.view.scene import PANEL, ROOT, Scene
from arborist.view.tree_panel import TreeLayout
from arborist.view.world_state import (
    BinState,
    CameraState,
    Detection,
    ObjectState,
    camera_from,
    frustum_segments,
)

ROBOT = RobotDescription.default()


@pytest.fixture
def scene():
    sink = RecordingSink()
    scene = Scene(sink, ROBOT)
    scene.build()
    sink.commands.clear()
    return scene


def _tree():
    return py_trees.composites.Sequence(
        "Sort",
        memory=True,
        children=[
            py_trees.behaviours.Success("home"),
            py_trees.composites.Selector(
                "pick", memory=False, children=[py_trees.behaviours.Failure("grasp")]
            ),
            py_trees.behaviours.Running("place"),
        ],
    )


def test_build_draws_arm_table_gripper_and_points_the_camera():
    sink = RecordingSink()
    Scene(sink, ROBOT).build()
    paths = set(sink.objects)
    assert f"{ROOT}/world/table" in paths
    assert f"{ROOT}/arm/frame_2/link_2_a" in paths
    assert f"{ROOT}/arm/frame_3/gripper/finger_a" in paths
    assert ("/Cameras/default/rotated/<object>", "position") in sink.properties
    assert ("/Grid", "visible") in sink.properties


def test_arm_frames_follow_q_and_an_unchanged_q_sends_nothing(scene):
    sink = scene.sink
    q = np.array([0.3, 0.5, -0.2])
    assert scene.update_arm(q) > 0
    frames = dh_frames(ROBOT, q)
    for i in range(4):
        np.testing.assert_allclose(sink.transforms[f"{ROOT}/arm/frame_{i}"], frames[i])
    np.testing.assert_allclose(scene.tool_position_m, frames[-1][:3, 3])
    sink.commands.clear()
    assert scene.update_arm(q.copy()) == 0
    assert sink.commands == []


def test_moving_only_the_elbow_leaves_the_upper_frames_alone(scene):
    scene.update_arm([0.1, 0.2, 0.3])
    scene.sink.commands.clear()
    scene.update_arm([0.1, 0.2, 0.6])
    moved = {path for op, path, _ in scene.sink.commands if op == "set_transform"}
    assert moved == {f"{ROOT}/arm/frame_3"}


def test_gripper_opening_moves_the_fingers_only_when_it_changes(scene):
    sink = scene.sink
    scene.update_arm(ROBOT.home_rad, 0.0)
    closed = sink.transforms[f"{ROOT}/arm/frame_3/gripper/finger_a"][2, 3]
    scene.update_arm(ROBOT.home_rad, 1.0)
    opened = sink.transforms[f"{ROOT}/arm/frame_3/gripper/finger_a"][2, 3]
    assert opened - closed == pytest.approx(ROBOT.gripper.max_opening_m / 2)
    sink.commands.clear()
    assert scene.update_arm(ROBOT.home_rad, 1.0) == 0


def test_bad_q_is_rejected_and_changes_nothing(scene):
    with pytest.raises(ValueError, match="finite"):
        scene.update_arm([0.0, np.nan, 0.0])
    assert scene.sink.commands == []


def test_tree_rows_are_recoloured_only_when_their_status_changes(scene):
    root = _tree()
    layout = TreeLayout.from_root(root)
    scene.set_tree(layout)
    rows = [
        p for p in scene.sink.objects if p.startswith(f"{PANEL}/row_") and p.endswith("/background")
    ]
    assert len(rows) == len(layout.rows) == 5
    root.tick_once()
    statuses = {node.id: node.status for node in root.iterate()}
    scene.sink.commands.clear()
    sent = scene.update_tree(statuses)
    assert sent == 4  # Sort, home, pick, grasp ran; place was never reached
    by_id = {row.id: f"{PANEL}/row_{k:03d}/background" for k, row in enumerate(layout.rows)}
    home = next(r for r in layout.rows if r.name == "home")
    assert scene.sink.properties[(by_id[home.id], "color")][:3] == list(STATUS_COLOURS["SUCCESS"])
    assert scene.update_tree(statuses) == 0
    scene.sink.commands.clear()
    assert scene.update_tree({"place": "SUCCESS"}) == 1  # by name
    assert scene.statuses[next(r.id for r in layout.rows if r.name == "place")] == "SUCCESS"


def test_setting_the_same_tree_again_redraws_nothing(scene):
    layout = TreeLayout.from_root(_tree())
    scene.set_tree(layout)
    scene.sink.commands.clear()
    scene.set_tree(TreeLayout(layout.rows))
    assert scene.sink.commands == []


def test_objects_are_added_moved_and_removed(scene):
    sink = scene.sink
    a = ObjectState("a", "yellow", 0.2, 0.05, height_m=0.04)
    b = ObjectState("b", "blue", 0.25, -0.05, shape="cylinder")
    scene.update_objects([a, b])
    assert {f"{ROOT}/world/objects/a", f"{ROOT}/world/objects/b"} <= set(sink.objects)
    np.testing.assert_allclose(sink.transforms[f"{ROOT}/world/objects/a"][:3, 3], [0.2, 0.05, 0.02])
    sink.commands.clear()
    moved = ObjectState("a", "yellow", 0.21, 0.05, height_m=0.04)
    assert scene.update_objects([moved, b]) == 1
    assert scene.update_objects([moved]) == 1
    assert f"{ROOT}/world/objects/b" not in sink.objects


def test_a_held_object_rides_with_the_tool(scene):
    sink = scene.sink
    scene.update_objects([ObjectState("a", "green", 0.2, 0.0, held=True)])
    q = np.array([0.4, 0.7, 0.1])
    scene.update_arm(q)
    tool = dh_frames(ROBOT, q)[-1][:3, 3]
    np.testing.assert_allclose(sink.transforms[f"{ROOT}/world/objects/a"][:3, 3], tool)


def test_detection_markers_are_reused_and_hidden(scene):
    sink = scene.sink
    scene.update_detections([Detection((0.2, 0.0, 0.03), "yellow"), Detection((0.1, 0.1, 0.03))])
    scene.update_detections([Detection((0.22, 0.0, 0.03), "yellow")])
    d1 = f"{ROOT}/camera/detections/d001"
    assert sink.properties[(d1, "visible")] is False
    sink.commands.clear()
    scene.update_detections([Detection((0.22, 0.0, 0.03), "yellow"), Detection((0.3, 0.1, 0.0))])
    assert sink.properties[(d1, "visible")] is True
    assert not [c for c in sink.commands if c[0] == "set_object"]  # markers reused


def test_trajectory_is_a_polyline_and_empty_clears_it(scene):
    sink = scene.sink
    points = np.c_[np.linspace(0.1, 0.3, 10), np.zeros(10), np.full(10, 0.1)]
    scene.update_trajectory(points)
    line = sink.objects[f"{ROOT}/trajectory"]
    assert line.geometry.position.shape == (3, 10)
    assert scene.update_trajectory(points.copy()) == 0
    scene.update_trajectory(np.zeros((0, 3)))
    assert f"{ROOT}/trajectory" not in sink.objects


def test_bins_are_drawn_once_and_redrawn_when_they_change(scene):
    sink = scene.sink
    bins = [BinState("yellow-light", "yellow", 0.05, 0.25)]
    scene.update_bins(bins)
    assert f"{ROOT}/world/bins/yellow-light/floor" in sink.objects
    assert scene.update_bins(bins) == 0
    scene.update_bins([])
    assert f"{ROOT}/world/bins/yellow-light/floor" not in sink.objects


def _camera():
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    pose[:3, 3] = [0.2, 0.0, 0.6]
    matrix = np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]])
    return CameraState(pose, matrix, 640, 480)


def test_the_frustum_reaches_the_table_at_the_image_corners():
    segments = frustum_segments(_camera())
    assert segments.shape == (16, 3)
    footprint = segments[3::4]
    np.testing.assert_allclose(footprint[:, 2], 0.0, atol=1e-12)
    half_width = 0.6 * 320 / 600
    np.testing.assert_allclose(np.abs(footprint[:, 0] - 0.2), half_width, atol=1e-9)


def test_the_camera_is_drawn_once(scene):
    assert scene.update_camera(_camera()) == 1
    assert scene.update_camera(_camera()) == 0


@given(  # cameras whose whole image sees the table (tilt + half field of view < 90 deg)
    st.floats(0.4, 1.0),
    st.floats(-0.15, 0.15),
    st.floats(-0.15, 0.15),
    st.floats(450.0, 900.0),
)
def test_the_frustum_footprint_projects_back_onto_the_image_corners(height, dx, dy, focal):
    from arborist.vision.camera_model import PinholeCamera

    pinhole = PinholeCamera.look_at(
        (0.2 + dx, dy, height),
        (0.2, 0.0, 0.0),
        fx_px=focal,
        fy_px=focal,
        cx_px=320,
        cy_px=240,
        width_px=640,
        height_px=480,
        up=(1.0, 0.0, 0.0),
    )
    camera = camera_from(pinhole)
    footprint = frustum_segments(camera, far_m=50.0)[3::4]  # the far end of each footprint edge
    np.testing.assert_allclose(footprint[:, 2], 0.0, atol=1e-9)
    pixels = pinhole.project(footprint)
    np.testing.assert_allclose(pixels, [[640, 0], [640, 480], [0, 480], [0, 0]], atol=1e-6)


def test_frustum_edges_that_miss_the_table_stop_at_the_far_distance():
    pose = np.eye(4)
    pose[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # looking along +x
    pose[:3, 3] = [0.0, 0.0, 0.5]
    camera = CameraState(pose, np.array([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]]), 640, 480)
    segments = frustum_segments(camera, far_m=2.0)
    edges = segments[1::4]  # each image corner's ray end
    lengths = np.linalg.norm(edges - pose[:3, 3], axis=1)
    top = edges[:, 2] > 0.5
    assert top.sum() == 2
    np.testing.assert_allclose(lengths[top], 2.0)
    np.testing.assert_array_less(lengths[~top], 2.0)
