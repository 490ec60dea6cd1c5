"""Vision benchmark: segmentation against a naive per-colour OpenCV pipeline, detect, track, render.

Run: python bench/bench_vision.py [--frames N] [--short]. One OpenCV thread (cv2.setNumThreads(1))
so the figures are per core.

1. Segmentation of 4 colours (yellow, green, blue, red) in the default world's 6 objects, at
   640x480 (the sim camera) and 1920x1080 (the same camera with its focal length and image scaled
   2.25x, centred): `Segmenter.segment` against the naive pipeline (per colour: BGR->HSV, inRange,
   opening and closing, findContours, the same blob moments). Both must find the same blobs
   (colour, area, box, centroid); each repeat times both, in turn (interleaved), and the best of
   the repeats counts. Target: naive / segment >= 2 at both sizes.
2. Detection (segment and map to the table), 3 colours at 640x480, target <= 3 ms per frame;
   tracking; rendering.
"""

from __future__ import annotations

import argparse
import time

import cv2
import msgspec
import numpy as np

from arborist.vision import Detector, Segmenter, Tracker, load_calibration
from arborist.vision.colours import DEFAULT_COLOURS, RED
from arborist.world import WORLDS_DIR, SimCamera, default_camera_path, load_sim_camera, load_world

TARGET_RATIO = 2.0
COLOURS = (*DEFAULT_COLOURS, RED)


def _ms_per_call(function, count: int, repeats: int = 5) -> float:
    """Best of `repeats` runs of `count` calls, ms per call (the machine is shared: best = least
    disturbed by other processes, as timeit reports)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(count):
            function()
        best = min(best, (time.perf_counter() - start) * 1000.0 / count)
    return best


def naive_segment(segmenter: Segmenter, frame: np.ndarray) -> list:
    """The baseline: every colour on its own, from its own BGR->HSV conversion of the frame."""
    blobs = []
    for colour in segmenter.colours:
        hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV_FULL)
        (s_lo, s_hi), (v_lo, v_hi) = colour.sv_bounds()
        mask = None
        for h_lo, h_hi in colour.hue_bounds():
            part = cv2.inRange(hsv, (h_lo, s_lo, v_lo), (h_hi, s_hi, v_hi))
            mask = part if mask is None else cv2.bitwise_or(mask, part)
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, segmenter._kernel)
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, segmenter._kernel)
        blobs.extend(segmenter._blobs(colour.name, mask))  # the same blob moments
    return blobs


def _key(blobs: list) -> list:
    return sorted((b.colour, b.area_px, b.bbox_px, b.centroid_px) for b in blobs)


def scaled_camera(camera, width_px: int, height_px: int):
    """The camera with image and focal length scaled to height_px, centred in width_px."""
    k = height_px / camera.height_px
    matrix = camera.matrix.copy()
    matrix[:2, :] *= k
    matrix[0, 2] += (width_px - camera.width_px * k) / 2
    matrix[2, :] = camera.matrix[2, :]
    return msgspec.structs.replace(camera, width_px=width_px, height_px=height_px, matrix=matrix)


def compare(frames: list[np.ndarray], segmenter: Segmenter, count: int, repeats: int) -> tuple:
    """ms per frame for naive and segment (best of interleaved repeats); checks equal blobs."""
    for frame in frames:
        ours, theirs = segmenter.segment(frame), naive_segment(segmenter, frame)
        if _key(ours) != _key(theirs):
            raise SystemExit(f"segment and the naive pipeline differ:\n{ours}\n{theirs}")
    n = len(frames)
    best_naive = best_ours = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(count):
            naive_segment(segmenter, frames[k % n])
        best_naive = min(best_naive, (time.perf_counter() - start) * 1000.0 / count)
        start = time.perf_counter()
        for k in range(count):
            segmenter.segment(frames[k % n])
        best_ours = min(best_ours, (time.perf_counter() - start) * 1000.0 / count)
    return best_naive, best_ours, len(segmenter.segment(frames[0]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="frames per timed run (best of 5)")
    parser.add_argument("--short", action="store_true", help="a smoke run: 10 frames, 2 repeats")
    args = parser.parse_args()
    frames_n, repeats = (10, 2) if args.short else (args.frames, 5)
    cv2.setNumThreads(1)
    world = load_world(WORLDS_DIR / "default.yaml", seed=0)
    camera, settings = load_sim_camera(default_camera_path())
    segmenter = Segmenter(COLOURS)
    print(f"opencv {cv2.__version__}, 1 thread, 6 objects; best of {repeats} x {frames_n} frames")
    print("1. segmentation, 4 colours: naive per-colour pipeline vs Segmenter.segment")
    worst = float("inf")
    for width, height in ((640, 480), (1920, 1080)):
        cam = camera if width == camera.width_px else scaled_camera(camera, width, height)
        sim = SimCamera(world, cam, settings)
        frames = [sim.render() for _ in range(4)]
        count = frames_n if width == 640 else max(2, frames_n // 5)
        naive_ms, ours_ms, blobs = compare(frames, segmenter, count, repeats)
        ratio = naive_ms / ours_ms
        worst = min(worst, ratio)
        print(
            f"  {width}x{height}: naive {naive_ms:7.3f} ms  segment {ours_ms:7.3f} ms  "
            f"ratio {ratio:5.2f}  ({blobs} blobs, the same in both)"
        )
    verdict = "meets" if worst >= TARGET_RATIO else "MISSES"
    print(f"  worst ratio {worst:.2f}: {verdict} the target >= {TARGET_RATIO:g}")

    sim = SimCamera(world, camera, settings)
    detector = Detector(load_calibration(default_camera_path().with_name("sim_calibration.yaml")))
    frames = [sim.render() for _ in range(8)]
    detections = [detector.detect(f) for f in frames]
    assert all(len(d) == 6 for d in detections), "benchmark scene: expected 6 objects per frame"
    i = iter(range(10**9))
    render_ms = _ms_per_call(sim.render, frames_n, repeats)
    detect_ms = _ms_per_call(lambda: detector.detect(frames[next(i) % 8]), frames_n, repeats)
    tracker = Tracker()
    t = iter(np.arange(10**6) / 30.0)
    track_ms = _ms_per_call(
        lambda: tracker.update(detections[next(i) % 8], next(t)), frames_n, repeats
    )
    cv2.setNumThreads(-1)
    print("2. 640x480, 3 colours")
    print(f"  detect all colours : {detect_ms:6.3f} ms/frame   (target <= 3 ms)")
    print(f"  track              : {track_ms:6.3f} ms/frame")
    print(f"  render (sim camera): {render_ms:6.3f} ms/frame")


if __name__ == "__main__":
    main()
