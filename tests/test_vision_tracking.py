"""Tracking: stable IDs over a moving 100-frame sequence, velocity estimates, gate, lost frames."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.vision import Detection, Detector, Tracker, VisionError, load_calibration
from arborist.vision.segment import Blob
from arborist.world import (
    WORLDS_DIR,
    SimCamera,
    default_camera_path,
    load_sim_camera,
    load_world,
)


def _det(colour, x, y):
    return Detection(colour, np.array([x, y]), Blob(colour, (0.0, 0.0), 100, (0, 0, 1, 1)))


def test_ids_stay_stable_over_100_moving_frames():
    world = load_world(WORLDS_DIR / "moving.yaml")
    camera, settings = load_sim_camera(default_camera_path(), seed=3)
    sim = SimCamera(world, camera, settings)
    detector = Detector(load_calibration(default_camera_path().with_name("sim_calibration.yaml")))
    tracker = Tracker(gate_m=0.02, max_lost_frames=3)
    dt = 1 / 30
    identity: dict[str, int] = {}
    velocity_at_80 = {}
    for frame in range(100):
        tracks = tracker.update(detector.detect(sim.render()), frame * dt)
        assert len(tracks) == len(world.objects)
        for obj in world.objects:
            nearest = min(tracks, key=lambda t: np.linalg.norm(t.position_m - obj.position_m))
            assert np.linalg.norm(nearest.position_m - obj.position_m) < 0.003
            assert identity.setdefault(obj.name, nearest.id) == nearest.id, f"{obj.name} changed id"
        if frame == 80:
            velocity_at_80 = {o.name: o.velocity_m_s.copy() for o in world.objects}
        world.step(dt)
    assert len(set(identity.values())) == 3
    for obj in world.objects:  # objects that did not bounce lately: the filter knows their velocity
        if np.array_equal(velocity_at_80[obj.name], obj.velocity_m_s):
            track = tracker.track(identity[obj.name])
            assert np.linalg.norm(track.velocity_m_s - obj.velocity_m_s) < 0.01


def test_velocity_estimate_converges():
    tracker = Tracker()
    for k in range(30):
        tracker.update([_det("blue", 0.1 + 0.05 * k * 0.1, 0.0)], k * 0.1)
    (track,) = tracker.tracks
    assert track.velocity_m_s == pytest.approx([0.05, 0.0], abs=1e-3)


def test_lost_track_coasts_then_is_dropped_and_gate_starts_new_track():
    tracker = Tracker(gate_m=0.02, max_lost_frames=2)
    first = tracker.update([_det("green", 0.2, 0.0)], 0.0)[0].id
    assert tracker.update([], 0.1)[0].id == first
    assert tracker.update([], 0.2)[0].lost_frames == 2
    assert tracker.update([], 0.3) == []
    new = tracker.update([_det("green", 0.2, 0.0)], 0.4)[0].id
    far = tracker.update([_det("green", 0.3, 0.0)], 0.5)
    assert new != first and {t.id for t in far} == {new, new + 1}


def test_colours_are_never_swapped():
    tracker = Tracker(gate_m=0.05)
    ids = {
        t.colour: t.id for t in tracker.update([_det("blue", 0.2, 0), _det("green", 0.21, 0)], 0)
    }
    tracks = tracker.update([_det("green", 0.2, 0), _det("blue", 0.21, 0)], 0.1)
    assert {t.colour: t.id for t in tracks} == ids


@given(st.permutations(list(range(5))), st.floats(-0.004, 0.004))
def test_assignment_does_not_depend_on_detection_order(order, jitter):
    points = [(0.15 + 0.03 * i, 0.02 * i) for i in range(5)]
    tracker = Tracker()
    first = tracker.update([_det("yellow", *p) for p in points], 0.0)
    ids = {tuple(np.round(t.position_m, 6)): t.id for t in first}
    moved = [_det("yellow", points[i][0] + jitter, points[i][1]) for i in order]
    second = tracker.update(moved, 0.1)
    assert len(second) == 5
    for t in second:
        original = min(ids, key=lambda p: np.linalg.norm(np.array(p) - t.position_m))
        assert ids[original] == t.id


def test_bad_settings_and_time_going_backwards():
    with pytest.raises(VisionError, match="gate_m"):
        Tracker(gate_m=0)
    tracker = Tracker()
    tracker.update([], 1.0)
    with pytest.raises(VisionError, match="backwards"):
        tracker.update([], 0.5)
