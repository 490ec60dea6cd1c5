"""The tree panel's rows and statuses, from a live py_trees root or a recorded header."""

from __future__ import annotations

import cv2
import numpy as np
import py_trees
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.view.tree_panel import (
    TreeLayout,
    TreeLayoutError,
    TreeRow,
    normalise_status,
    render_label,
    resolve_statuses,
    statuses_from_root,
)


def _tree():
    grasp = py_trees.behaviours.Failure("grasp")
    retry = py_trees.decorators.Retry("retry grasp", grasp, num_failures=2)
    return py_trees.composites.Sequence(
        "Sort",
        memory=True,
        children=[py_trees.behaviours.Success("home"), retry, py_trees.behaviours.Success("place")],
    )


def test_layout_is_preorder_with_depths():
    layout = TreeLayout.from_root(_tree())
    assert [(r.name, r.depth) for r in layout.rows] == [
        ("Sort", 0),
        ("home", 1),
        ("retry grasp", 1),
        ("grasp", 2),
        ("place", 1),
    ]
    assert layout.rows[2].kind == "Retry"


def test_statuses_from_a_ticked_root():
    root = _tree()
    root.tick_once()
    statuses = statuses_from_root(root)
    layout = TreeLayout.from_root(root)
    by_name = {row.name: statuses[row.id] for row in layout.rows}
    assert by_name["home"] == "SUCCESS"
    assert by_name["retry grasp"] == "RUNNING"
    assert by_name["place"] == "INVALID"


rows = st.lists(
    st.tuples(st.text(min_size=1, max_size=30), st.integers(0, 6), st.text(max_size=12)),
    min_size=1,
    max_size=30,
)


@given(rows)
def test_layout_json_round_trip(items):
    layout = TreeLayout(
        tuple(TreeRow(f"id-{i}", name, depth, kind) for i, (name, depth, kind) in enumerate(items))
    )
    assert TreeLayout.from_json(layout.to_json()) == layout


@given(
    st.recursive(
        st.none() | st.integers() | st.text(), lambda c: st.lists(c) | st.dictionaries(st.text(), c)
    )
)
def test_malformed_layout_json_raises_only_tree_layout_errors(data):
    try:
        TreeLayout.from_json(data)
    except TreeLayoutError:
        pass


def test_duplicate_ids_are_rejected():
    row = {"id": "x", "name": "a", "depth": 0}
    with pytest.raises(TreeLayoutError, match="unique"):
        TreeLayout.from_json([row, row])


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (py_trees.common.Status.RUNNING, "RUNNING"),
        ("success", "SUCCESS"),
        ("F", "FAILURE"),
        ("idle", "INVALID"),
        (None, "INVALID"),
    ],
)
def test_statuses_are_normalised(value, expected):
    assert normalise_status(value) == expected


def test_an_unknown_status_is_an_error():
    with pytest.raises(ValueError, match="not a node status"):
        normalise_status("WAITING")


def test_statuses_by_name_reach_every_row_with_that_name():
    layout = TreeLayout.from_json(
        [
            {"id": "1", "name": "root", "depth": 0},
            {"id": "2", "name": "grasp", "depth": 1},
            {"id": "3", "name": "grasp", "depth": 1},
        ]
    )
    assert resolve_statuses(layout, {"grasp": "RUNNING", "unknown": "SUCCESS", "1": "S"}) == {
        "2": "RUNNING",
        "3": "RUNNING",
        "1": "SUCCESS",
    }


def _alpha(png: bytes) -> np.ndarray:
    image = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
    assert image.ndim == 3 and image.shape[2] == 4  # RGBA
    assert (image[..., :3] == 0).all()  # black text
    return image[..., 3]


def test_labels_are_black_text_on_a_transparent_png():
    alpha = _alpha(render_label("approach target", 400, 40))
    assert alpha.shape == (40, 400)
    drawn = alpha > 128
    assert drawn.sum() > 100  # text was drawn
    assert alpha[0].max() == 0 and alpha[:, 0].max() == 0  # the background stays clear
    columns = np.flatnonzero(drawn.any(axis=0))
    assert columns[0] < 40 and columns[-1] < 390  # left aligned, inside the label


def test_long_labels_are_shrunk_then_cut_to_fit():
    alpha = _alpha(
        render_label("a very long behaviour name that cannot possibly fit " * 3, 200, 40)
    )
    assert alpha[:, -4:].max() == 0  # nothing drawn over the right margin
