"""The feeder's shared state board: the newest value of each kind, never a torn or lost one."""

from __future__ import annotations

import os
import pickle

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist.view.backend import ViewError
from arborist.view.feeder import SLOT_BYTES, StateBoard, encode_state
from arborist.view.scene import STATE_KINDS


@pytest.fixture
def board_pair():
    writer, path = StateBoard.create()
    reader = StateBoard.attach(path)
    os.unlink(path)
    yield writer, reader
    writer.close()
    reader.close()


def _drain(reader: StateBoard, frames: int) -> dict:
    changed = reader.read_changed()
    reader.mark_applied({k: seq for k, (seq, _) in changed.items()}, frames, 0)
    return {k: pickle.loads(data) for k, (_, data) in changed.items()}


writes = st.lists(
    st.tuples(st.sampled_from(STATE_KINDS), st.integers(), st.booleans()), max_size=40
)


@settings(max_examples=60, deadline=None)
@given(writes)
def test_the_reader_ends_with_the_newest_value_of_every_kind(ops):
    writer, path = StateBoard.create()
    reader = StateBoard.attach(path)
    try:
        newest, seen, unapplied = {}, {}, set()
        for frames, (kind, value, read_now) in enumerate(ops, 1):
            replaced = writer.write(kind, pickle.dumps(value))
            assert replaced == (kind in unapplied)  # counted as coalesced by the view
            newest[kind] = value
            unapplied.add(kind)
            if read_now:
                seen.update(_drain(reader, frames))
                unapplied.clear()
                assert writer.all_applied()
        seen.update(_drain(reader, len(ops) + 1))
        assert seen == newest
        assert writer.all_applied()
        assert _drain(reader, len(ops) + 2) == {}  # nothing twice
    finally:
        writer.close()
        reader.close()
        os.unlink(path)


def test_counters_travel_from_the_feeder_to_the_run(board_pair):
    writer, reader = board_pair
    writer.write("robot", encode_state("robot", ((0.1, 0.2, 0.3), 0.5)))
    assert not writer.all_applied()
    changed = reader.read_changed()
    reader.mark_applied({k: s for k, (s, _) in changed.items()}, frames=7, messages=42)
    assert (writer.frames, writer.messages) == (7, 42)
    assert writer.all_applied()


def test_a_value_too_big_for_its_slot_is_refused_and_changes_nothing(board_pair):
    writer, reader = board_pair
    writer.write("robot", pickle.dumps("before"))
    with pytest.raises(ViewError, match=r"'robot' state of \d+ bytes exceeds"):
        writer.write("robot", b"x" * (SLOT_BYTES["robot"] + 1))
    assert _drain(reader, 1) == {"robot": "before"}


def test_statuses_go_over_as_text():
    import uuid

    import py_trees

    key = uuid.uuid4()
    data = encode_state("statuses", {key: py_trees.common.Status.RUNNING, "home": "SUCCESS"})
    assert pickle.loads(data) == {str(key): "RUNNING", "home": "SUCCESS"}
