"""Segmenting in regions of interest finds exactly the blobs of the whole frame."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist.vision import Segmenter
from arborist.vision.colours import BUILTIN_COLOURS, ColourRange
from arborist.world import WORLDS_DIR, SimCamera, default_camera_path, load_sim_camera, load_world

COLOURS = (
    *BUILTIN_COLOURS.values(),
    ColourRange("dim_cyan", (170.0, 200.0), (0.2, 0.9), (0.1, 0.8)),
)


def _key(blobs) -> list:
    return [(b.colour, b.area_px, b.bbox_px, b.centroid_px) for b in blobs]


def _hsv_to_bgr(h_deg: float, s: float, v: float) -> tuple[int, int, int]:
    pixel = np.array([[[round(h_deg * 255 / 360) % 256, round(s * 255), round(v * 255)]]], np.uint8)
    return tuple(int(c) for c in cv2.cvtColor(pixel, cv2.COLOR_HSV2BGR_FULL)[0, 0])


def scene(seed: int, width: int, height: int) -> np.ndarray:
    """A grey noisy frame with coloured discs, boxes and lines, some touching, some at the edge."""
    rng = np.random.default_rng(seed)
    grey = rng.normal(110, 12, (height, width, 1)) + rng.normal(0, 3, (height, width, 3))
    frame = np.clip(grey, 0, 255).astype(np.uint8)
    for _ in range(rng.integers(0, 14)):
        colour = _hsv_to_bgr(rng.uniform(0, 360), rng.uniform(0.1, 1.0), rng.uniform(0.1, 1.0))
        x, y = int(rng.integers(-10, width + 10)), int(rng.integers(-10, height + 10))
        size = int(rng.integers(1, 40))
        kind = rng.integers(0, 3)
        if kind == 0:
            cv2.circle(frame, (x, y), size, colour, -1)
        elif kind == 1:
            cv2.rectangle(frame, (x, y), (x + size, y + int(rng.integers(1, 40))), colour, -1)
        else:
            end = (x + int(rng.integers(-60, 60)), y + int(rng.integers(-60, 60)))
            cv2.line(frame, (x, y), end, colour, int(rng.integers(1, 6)))
    speckle = rng.random((height, width)) < rng.uniform(0, 0.003)
    frame[speckle] = rng.integers(0, 256, (int(speckle.sum()), 3))
    return frame


@settings(max_examples=120, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    width=st.integers(8, 220),
    height=st.integers(8, 160),
    kernel_px=st.sampled_from([1, 2, 3, 4, 5]),
    min_area_px=st.sampled_from([1, 10, 60]),
)
def test_regions_find_the_whole_frames_blobs(seed, width, height, kernel_px, min_area_px):
    frame = scene(seed, width, height)
    kwargs = {"kernel_px": kernel_px, "min_area_px": min_area_px}
    fast = Segmenter(COLOURS, **kwargs).segment(frame)
    whole = Segmenter(COLOURS, use_regions=False, **kwargs).segment(frame)
    assert _key(fast) == _key(whole)


@pytest.mark.parametrize("seed", range(4))
def test_regions_find_the_sim_cameras_objects_as_the_whole_frame_does(seed):
    world = load_world(WORLDS_DIR / "default.yaml", seed=seed)
    camera, render = load_sim_camera(default_camera_path())
    frame = SimCamera(world, camera, render).render()
    fast = Segmenter(COLOURS).segment(frame)
    assert len(fast) == len(world.objects)
    assert _key(fast) == _key(Segmenter(COLOURS, use_regions=False).segment(frame))


def test_a_frame_full_of_candidates_is_processed_whole():
    rng = np.random.default_rng(1)
    frame = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)  # saturated noise everywhere
    segmenter = Segmenter(COLOURS, min_area_px=1)
    assert segmenter.regions(segmenter.hsv(frame)) == [((0, 0, 160, 120), (0, 0, 160, 120))]
    whole = Segmenter(COLOURS, min_area_px=1, use_regions=False).segment(frame)
    assert _key(segmenter.segment(frame)) == _key(whole)
