"""The camera never blocks a tick: frames come from a capture thread (a live camera) or are
taken in robot time and rendered off the tick (the sim camera, with a settable latency)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from arborist.mission import MissionRun, validate_mission
from arborist.vision.sources import FrameGrabber, ScheduledCapture
from arborist.world import WORLDS_DIR, SimCamera, load_world

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"


class GatedCamera:
    """Stands in for a webcam whose read() blocks until the test lets a frame through (or, so a
    test that waits for it fails instead of hanging, until GATE_S has passed)."""

    GATE_S = 10.0

    def __init__(self):
        self.count = 0
        self.gate = threading.Semaphore(0)
        self.reading = threading.Event()
        self.closed = threading.Event()

    def read(self) -> np.ndarray:
        self.reading.set()
        if not self.gate.acquire(timeout=self.GATE_S):
            raise RuntimeError("the test never let a frame through")
        self.count += 1
        return np.full((4, 4, 3), self.count % 256, np.uint8)

    def close(self) -> None:
        self.closed.set()
        self.gate.release()  # a read still blocked returns


def _wait_for(condition, timeout_s: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.005)
    return condition()


def test_a_live_cameras_frames_are_read_on_a_thread_and_never_waited_for():
    """latest() answers at once while the camera's read() is blocked: with nothing before the
    first frame, then always the newest one delivered, stamped when it was delivered."""
    clock = time.monotonic
    camera = GatedCamera()
    grabber = FrameGrabber(camera, clock)
    try:
        assert camera.reading.wait(5)  # the thread is inside read(), blocked at the gate
        started = time.monotonic()
        assert grabber.latest() is None  # nothing yet, and no waiting for it
        for _ in range(20):
            assert grabber.latest() is None
        assert time.monotonic() - started < GatedCamera.GATE_S / 2  # did not sit at the gate
        camera.gate.release()  # frame 1
        assert _wait_for(lambda: grabber.latest() is not None)
        first = grabber.latest()
        assert first.number == 1 and int(first.image[0, 0, 0]) == 1
        for _ in range(20):  # the camera is blocked on frame 2: the newest stays frame 1
            assert grabber.latest() is first
        camera.gate.release()  # frame 2
        assert _wait_for(lambda: grabber.latest().number == 2)
        later = grabber.latest()
        assert later.time_s >= first.time_s and int(later.image[0, 0, 0]) == 2
        now = clock()
        assert later.age_s(now) == now - later.time_s and later.age_s(now) >= 0.0
    finally:
        grabber.close()
    assert camera.closed.is_set()


def test_the_sim_camera_delivers_pictures_a_latency_after_they_were_taken():
    world = load_world(WORLDS_DIR / "moving.yaml")
    camera = SimCamera(world, *_sim_camera())
    now = [0.0]
    capture = ScheduledCapture(
        camera.snapshot, camera.render, lambda: now[0], rate_hz=20.0, latency_s=0.1
    )
    try:
        seen = []
        for tick in range(40):  # 0.4 s at 100 Hz
            now[0] = tick * 0.01
            world.step(0.01)
            capture.poll()
            frame = capture.latest()
            seen.append(None if frame is None else (frame.number, frame.time_s))
        # Pictures start once someone looks (the first latest(), at t=0): the first is taken
        # at the next tick (t=0.01) and arrives 0.1 s later.
        assert seen[:11] == [None] * 11
        assert seen[11] == (1, pytest.approx(0.01))
        number, taken_s = seen[-1]
        assert taken_s == pytest.approx(0.26) and number == 6
        assert capture.taken == 8
    finally:
        capture.close()


class CountingCamera:
    """The sim camera's snapshot and render, counting the pictures drawn and by which thread."""

    def __init__(self):
        self.world = load_world(WORLDS_DIR / "moving.yaml")
        self.camera = SimCamera(self.world, *_sim_camera())
        self.drawn: list[str] = []

    def render(self, scene) -> np.ndarray:
        self.drawn.append(threading.current_thread().name)
        return self.camera.render(scene)


def _look(capture, now, world, ticks: int, every: int, tick_s: float = 0.0) -> list:
    frames = []
    for tick in range(ticks):
        time.sleep(tick_s)  # wall time for the worker, as a paced run has
        now[0] = tick * 0.01
        world.step(0.01)
        capture.poll()
        if tick % every == 0:
            frames.append(capture.latest())
    return frames


def test_a_picture_nobody_is_shown_is_never_drawn():
    # A node that looks now and then (detect) sees one picture in many: the rest stay snapshots.
    sim, now = CountingCamera(), [0.0]
    capture = ScheduledCapture(sim.camera.snapshot, sim.render, lambda: now[0], rate_hz=30.0)
    try:
        frames = _look(capture, now, sim.world, ticks=300, every=50)  # 3 s, a look every 0.5 s
        delivered = {frame.number for frame in frames if frame is not None}
        assert capture.taken > 80
        assert len(sim.drawn) == len(delivered) <= 6
        assert all(name == threading.current_thread().name for name in sim.drawn)
    finally:
        capture.close()


def test_a_consumer_looking_every_frame_gets_pictures_drawn_ahead_once():
    # A tracker looks every tick: each picture is drawn on the worker before it is due, and
    # none twice; only those the worker had not begun are drawn in the tick (`late`).
    sim, now = CountingCamera(), [0.0]
    capture = ScheduledCapture(
        sim.camera.snapshot, sim.render, lambda: now[0], rate_hz=30.0, latency_s=0.05
    )
    try:
        looked = _look(capture, now, sim.world, ticks=100, every=1, tick_s=0.003)
        frames = [frame for frame in looked if frame is not None]
        assert len({f.number for f in frames}) >= 25
        assert len(sim.drawn) <= capture.taken
        in_tick = sim.drawn.count(threading.current_thread().name)
        assert in_tick == capture.late < capture.taken / 2, (capture.late, capture.taken)
    finally:
        capture.close()


def test_a_sim_picture_is_the_same_whichever_thread_renders_it():
    world = load_world(WORLDS_DIR / "moving.yaml")
    camera = SimCamera(world, *_sim_camera())
    scene = camera.snapshot()
    world.step(0.5)  # the world moves on; the scene does not
    assert np.array_equal(camera.render(scene), camera.render(scene))
    assert not np.array_equal(camera.render(scene), camera.render(camera.snapshot()))


def _sim_camera():
    from arborist.world.camera_file import default_camera_path, load_sim_camera

    return load_sim_camera(default_camera_path(), seed=0)


def track_mission(tmp_path: Path, latency_s: float) -> Path:
    text = (MISSIONS / "track.yaml").read_text()
    text = text.replace("world: worlds/moving.yaml", f"world: {MISSIONS}/worlds/moving.yaml")
    camera = "camera: {source: sim, calibration: cameras/sim_calibration.yaml}"
    assert camera in text
    text = text.replace(
        camera,
        f"camera: {{source: sim, calibration: {MISSIONS}/cameras/sim_calibration.yaml, "
        f"latency_s: {latency_s}}}",
    )
    path = tmp_path / "track.yaml"
    path.write_text(text)
    return path


def test_tracking_with_a_100_ms_camera_latency_follows_and_no_tick_waits(tmp_path):
    mission, issues = validate_mission(track_mission(tmp_path, 0.1))
    assert issues == []
    durations = []
    with MissionRun(mission, device="sim", report_path=tmp_path / "r.json") as run:
        run.start()
        while True:
            started = time.perf_counter()
            status = run.tick()
            durations.append(time.perf_counter() - started)
            ended = run.verdict(status)
            if ended is not None:
                break
            run.robot.sleep(run.period_s)
        capture = run.context.resource("camera").capture
        late, taken, longest_s = capture.late, capture.taken, capture.longest_latest_s
        result = run.finish(*ended)
    assert result.outcome == "success", result.reason
    (entry,) = result.report.to_dict()["objects"]
    assert entry["done"]["mean_error_mm"] < 5.0 and entry["done"]["max_error_mm"] < 15.0
    assert taken > 250  # 30 pictures a second for the run
    # Getting the newest frame never waits for the camera: a picture the worker had not
    # finished when it was due is rendered again in the tick (`late`, a millisecond or so,
    # more on a busy machine), never waited for; no call came near a frame period (33 ms) and
    # the median tick is far below one.
    assert late < taken, (late, taken)
    assert longest_s < 1 / 30, (longest_s, late, taken)
    assert float(np.median(durations)) < 0.005


def test_the_latency_is_deterministic_on_the_simulator(tmp_path):
    errors = []
    for _ in range(2):
        mission, _ = validate_mission(track_mission(tmp_path, 0.1))
        with MissionRun(mission, device="sim", report_path=tmp_path / "r.json") as run:
            run.start()
            result = run.finish(*run.loop())
        errors.append(result.report.to_dict()["objects"][0]["done"])
    assert errors[0] == errors[1]


def test_camera_timing_fields_are_checked(tmp_path):
    calibration = MISSIONS / "cameras" / "sim_calibration.yaml"
    path = tmp_path / "m.yaml"
    path.write_text(
        "name: m\ndevice: mock\n"
        f"camera: {{source: 0, calibration: {calibration}, latency_s: 0.1, max_age_s: -1}}\n"
        "tree: succeed\n"
    )
    found = [i.message for i in validate_mission(path)[1]]
    assert "camera: latency_s is a setting of the simulated camera (source: sim)" in found
    assert "camera: max_age_s: expected a number from 0.001 to 60, got -1" in found
