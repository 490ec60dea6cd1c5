"""Vision benchmark: ms per 640x480 frame to detect all colours, and ms per frame to track.

Run: python bench/bench_vision.py [--frames N]. One OpenCV thread (cv2.setNumThreads(1)) so the
figure is per core; target <= 3 ms per frame for detection. Rendering is timed separately.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from arborist.vision import Detector, Tracker, load_calibration
from arborist.world import WORLDS_DIR, SimCamera, default_camera_path, load_sim_camera, load_world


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=200, help="frames per timed run (best of 5)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    world = load_world(WORLDS_DIR / "default.yaml", seed=0)
    camera, settings = load_sim_camera(default_camera_path())
    sim = SimCamera(world, camera, settings)
    detector = Detector(load_calibration(default_camera_path().with_name("sim_calibration.yaml")))
    frames = [sim.render() for _ in range(8)]
    detections = [detector.detect(f) for f in frames]
    assert all(len(d) == 6 for d in detections), "benchmark scene: expected 6 objects per frame"

    i = iter(range(10**9))
    render_ms = _ms_per_call(sim.render, args.frames)
    detect_ms = _ms_per_call(lambda: detector.detect(frames[next(i) % 8]), args.frames)
    tracker = Tracker()
    t = iter(np.arange(10**6) / 30.0)
    track_ms = _ms_per_call(lambda: tracker.update(detections[next(i) % 8], next(t)), args.frames)
    cv2.setNumThreads(-1)
    print(
        f"opencv {cv2.__version__}, 640x480, 6 objects, 3 colours, 1 thread, "
        f"best of 5 x {args.frames} frames"
    )
    print(f"detect all colours : {detect_ms:6.3f} ms/frame   (target <= 3 ms)")
    print(f"track              : {track_ms:6.3f} ms/frame")
    print(f"render (sim camera): {render_ms:6.3f} ms/frame")


if __name__ == "__main__":
    main()
