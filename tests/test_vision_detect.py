"""Detection accuracy on the simulated camera: every object within 3 mm, no false objects."""

import math

import cv2
import numpy as np
import pytest

from arborist.vision import (
    Checkerboard,
    ColourRange,
    Detector,
    Segmenter,
    VisionError,
    calibrate,
    colour_from_mapping,
)
from arborist.world import (
    WORLDS_DIR,
    RenderSettings,
    SimCamera,
    default_camera_path,
    load_sim_camera,
    load_world,
)

BOARD = Checkerboard(9, 6, 0.02, (0.24, -0.08), math.pi / 2)


@pytest.fixture(scope="module")
def sim_camera():
    return load_sim_camera(default_camera_path())[0]


@pytest.fixture(scope="module", params=["given", "estimated"])
def calibration(request, sim_camera):
    world = load_world(WORLDS_DIR / "empty.yaml")
    world.checkerboard = BOARD
    frame = SimCamera(world, sim_camera, RenderSettings(seed=7)).render()
    matrix = sim_camera.matrix if request.param == "given" else None
    return calibrate(frame, BOARD, matrix=matrix)


@pytest.mark.parametrize("seed", range(6))
def test_every_object_found_within_3_mm(seed, sim_camera, calibration):
    world = load_world(WORLDS_DIR / "default.yaml", seed=seed)
    frame = SimCamera(world, sim_camera, RenderSettings(seed=seed)).render()
    assert frame.shape == (480, 640, 3)
    heights = {c: 0.031 for c in ("yellow", "green", "blue")}
    found = Detector(calibration, object_height_m=heights, region=world.workspace).detect(frame)
    assert len(found) == len(world.objects) == 6
    for obj in world.objects:
        errors = [
            np.linalg.norm(d.position_m - obj.position_m) for d in found if d.colour == obj.colour
        ]
        assert min(errors) < 0.003, (
            f"{obj.name}: nearest detection {min(errors) * 1000:.2f} mm away"
        )


@pytest.mark.parametrize("seed", range(4))
def test_empty_scene_gives_no_objects(seed, sim_camera, calibration):
    world = load_world(WORLDS_DIR / "empty.yaml")
    frame = SimCamera(world, sim_camera, RenderSettings(seed=seed, noise_sigma=6.0)).render()
    colours = [ColourRange("red", (340.0, 20.0)), *Segmenter().colours]
    assert Detector(calibration, colours).detect(frame) == []


def test_held_object_is_not_seen(sim_camera, calibration):
    world = load_world(WORLDS_DIR / "default.yaml", seed=1)
    world.object("blue-light").held = True
    found = Detector(calibration).detect(SimCamera(world, sim_camera).render())
    assert sorted(d.colour for d in found) == ["blue", "green", "green", "yellow", "yellow"]


def test_mission_colour_red_wraps_through_zero_hue(sim_camera, calibration):
    world = load_world(WORLDS_DIR / "default.yaml", seed=2)
    world.objects[0].colour = "red"
    world.objects[1].rgb = (200, 30, 70)  # a crimson, hue ~345 deg, on the other side of 0
    world.objects[1].colour = "red"
    red = colour_from_mapping("red", {"hue_deg": [330, 25], "saturation": [0.4, 1.0]})
    assert red.wraps
    found = Detector(calibration, [red]).detect(SimCamera(world, sim_camera).render())
    assert len(found) == 2
    for obj in world.objects[:2]:
        assert min(np.linalg.norm(d.position_m - obj.position_m) for d in found) < 0.003


def test_blobs_have_centroid_area_and_box():
    frame = np.full((120, 160, 3), 200, np.uint8)
    cv2.rectangle(frame, (40, 30), (59, 49), (200, 90, 20), -1)  # BGR blue square 20x20 px
    (blob,) = Segmenter(min_area_px=10).segment(frame)
    assert blob.colour == "blue"
    assert blob.centroid_px == pytest.approx((49.5, 39.5), abs=0.01)
    assert 392 <= blob.area_px <= 400  # the opening rounds the four corners
    assert blob.bbox_px == (40, 30, 20, 20)


def test_one_colour_conversion_serves_all_colours(monkeypatch):
    calls = []
    real = cv2.cvtColor

    def counting(*args, **kwargs):
        calls.append(args[1])
        return real(*args, **kwargs)

    monkeypatch.setattr(cv2, "cvtColor", counting)
    Segmenter().segment(np.zeros((48, 64, 3), np.uint8))
    assert calls == [cv2.COLOR_BGR2HSV_FULL]


@pytest.mark.parametrize(
    "thresholds, message",
    [
        ({"saturation": [0, 1]}, "hue_deg"),
        ({"hue_deg": [10, 400]}, "0..360"),
        ({"hue_deg": [10, 20], "value": [0.9, 0.1]}, "exceeds"),
        ({"hue_deg": [10, 20], "sat": [0, 1]}, "unknown"),
        ({"hue_deg": "red"}, "two numbers"),
    ],
)
def test_bad_colour_thresholds_are_rejected(thresholds, message):
    with pytest.raises(VisionError, match=message):
        colour_from_mapping("mine", thresholds)


def test_bad_frames_are_rejected():
    with pytest.raises(VisionError, match="BGR"):
        Segmenter().segment(np.zeros((10, 10), np.uint8))
    with pytest.raises(VisionError, match="8-bit"):
        Segmenter().segment(np.zeros((10, 10, 3), np.float32))
