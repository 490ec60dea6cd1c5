"""Camera sources behind one small interface: read() -> BGR frame, close(), context manager;
and frames that never make a tick wait: the newest one with its capture time.

`open_camera(spec)` picks the source: "sim" (the simulated camera, needs a world), an index or a
device path (OpenCV VideoCapture), a video file, or a folder of images.

`open_frames(spec, clock=...)` gives a `FrameSource` for the control loop: `latest()` returns
the newest `Frame` (image, capture time in the robot's clock, number) or None, at once:

- a live camera (index or /dev/video*) is read by a background thread (`FrameGrabber`);
- the simulated camera takes its pictures at robot-time instants (`rate_hz`), from a snapshot
  of the world at that instant, delivered `latency_s` of robot time later and drawn only if
  delivered (`ScheduledCapture`): deterministic on the simulator, like a camera with a lag;
- files and image folders are decoded when asked (`PolledFrames`; no camera to wait for).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np

from arborist.vision.errors import CameraError, EndOfStreamError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@runtime_checkable
class CameraSource(Protocol):
    """What the skills read frames from."""

    def read(self) -> np.ndarray: ...

    def close(self) -> None: ...


class _Closing:
    def __enter__(self) -> Any:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:  # pragma: no cover - overridden
        pass


class VideoCaptureSource(_Closing):
    """A live camera (index or device path) or a video file, through cv2.VideoCapture."""

    def __init__(
        self, target: int | str, *, width_px: int | None = None, height_px: int | None = None
    ):
        self.target = target
        self._capture = cv2.VideoCapture(target)
        if not self._capture.isOpened():
            self._capture.release()
            raise CameraError(f"camera {target!r}: OpenCV VideoCapture cannot open it")
        if width_px:
            self._capture.set(cv2.CAP_PROP_FRAME_WIDTH, width_px)
        if height_px:
            self._capture.set(cv2.CAP_PROP_FRAME_HEIGHT, height_px)

    def read(self) -> np.ndarray:
        """The next frame; EndOfStreamError when a video file ends or a camera stops delivering."""
        ok, frame = self._capture.read()
        if not ok or frame is None:
            raise EndOfStreamError(f"camera {self.target!r}: no more frames")
        return frame

    def close(self) -> None:
        self._capture.release()


class ImageFolderSource(_Closing):
    """The images of a folder in name order, one per read(); `loop` restarts at the end."""

    def __init__(self, folder: str | Path, *, loop: bool = False):
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise CameraError(f"image folder {self.folder}: not a folder")
        self.files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise CameraError(
                f"image folder {self.folder}: no images ({', '.join(IMAGE_SUFFIXES)})"
            )
        self.loop = loop
        self._next = 0

    def read(self) -> np.ndarray:
        """The next image as BGR; EndOfStreamError after the last one unless looping."""
        if self._next >= len(self.files):
            if not self.loop:
                raise EndOfStreamError(
                    f"image folder {self.folder}: all {len(self.files)} images read"
                )
            self._next = 0
        path = self.files[self._next]
        self._next += 1
        frame = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if frame is None:
            raise CameraError(f"image {path}: OpenCV cannot decode it")
        return frame

    def close(self) -> None:
        self._next = len(self.files)
        self.loop = False


def open_camera(
    spec: int | str | Path,
    *,
    world: Any = None,
    camera_file: str | Path | None = None,
    seed: int = 0,
) -> CameraSource:
    """Open a camera source.

    spec: "sim" (simulated camera over `world`, a World, with `camera_file` or the default sim
    camera), an int or digit string (camera index), "/dev/video*" (device path), a video file,
    or a folder of images.
    """
    if isinstance(spec, str) and spec == "sim":
        if world is None:
            raise CameraError("camera 'sim': needs a world to look at (pass world=...)")
        from arborist.world.camera_file import default_camera_path, load_sim_camera
        from arborist.world.render import SimCamera

        camera, settings = load_sim_camera(camera_file or default_camera_path(), seed=seed)
        return SimCamera(world, camera, settings)
    if isinstance(spec, bool):
        raise CameraError(f"camera spec must be 'sim', an index or a path, got {spec!r}")
    if isinstance(spec, int) or (isinstance(spec, str) and spec.lstrip("-").isdigit()):
        if int(spec) < 0:  # some OpenCV backends crash on a negative index
            raise CameraError(f"camera index must be >= 0, got {spec}")
        return VideoCaptureSource(int(spec))
    path = Path(spec)
    if str(path).startswith("/dev/"):
        return VideoCaptureSource(str(path))
    if path.is_dir():
        return ImageFolderSource(path)
    if path.is_file():
        return VideoCaptureSource(str(path))
    raise CameraError(
        f"camera {str(spec)!r}: no such file or folder; use 'sim', a camera index, a device path, "
        "a video file or an image folder"
    )


# ----------------------------------------------------------------------------- frames
Clock = Callable[[], float]
"""The robot's clock, s (robot.now)."""


@dataclass(frozen=True)
class Frame:
    """One picture: BGR `image`, its capture time `time_s` (robot clock, s), its `number`."""

    image: np.ndarray
    time_s: float
    number: int

    def age_s(self, now_s: float) -> float:
        """How old the picture is at robot time `now_s`, s."""
        return now_s - self.time_s


class FrameSource(Protocol):
    """What the skills read: the newest frame, without waiting."""

    def latest(self) -> Frame | None: ...

    def poll(self) -> None: ...

    def close(self) -> None: ...


class PolledFrames:
    """Files and image folders: the next image decoded when asked, stamped with the clock."""

    def __init__(self, source: CameraSource, clock: Clock):
        self.source = source
        self.clock = clock
        self._number = 0

    def poll(self) -> None:
        """Nothing to do between ticks."""

    def latest(self) -> Frame | None:
        self._number += 1
        return Frame(self.source.read(), float(self.clock()), self._number)

    def close(self) -> None:
        self.source.close()


class FrameGrabber:
    """A live camera read continuously on a background thread; `latest()` never waits.

    Each frame is stamped with the clock when the camera delivered it. If the camera fails, the
    next `latest()` raises its error (CameraError naming the camera).
    """

    def __init__(self, source: CameraSource, clock: Clock):
        self.source = source
        self.clock = clock
        self._newest: Frame | None = None
        self._error: BaseException | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="arborist-camera", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        number = 0
        while not self._stop.is_set():
            try:
                image = self.source.read()
            except Exception as error:  # the camera's own failure, raised to the reader
                with self._lock:
                    self._error = error
                return
            number += 1
            frame = Frame(image, float(self.clock()), number)
            with self._lock:
                self._newest = frame

    def poll(self) -> None:
        """Nothing to do between ticks: the thread keeps reading."""

    def latest(self) -> Frame | None:
        with self._lock:
            if self._error is not None and self._newest is None:
                raise self._error
            return self._newest

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self.source.close()


class ScheduledCapture:
    """A simulated camera in the robot's clock: a picture every 1/rate_hz s of robot time,
    taken from `snapshot()` (the world at that instant) and delivered `latency_s` after it was
    taken, rendered by `render(snapshot)` (a pure function of the snapshot).

    `poll()` (a tick hook, before every tick) takes the pictures that are due while someone is
    looking (a `latest()` call within the last `IDLE_S` of robot time), so a run that does not
    use the camera pays nothing for it. A picture is rendered only if it is delivered: a node
    that looks once (detect) sees one of the thirty pictures a second, and the others are never
    drawn. For a consumer that looked since each of the last two pictures (a tracker, looking
    every tick), each picture is rendered ahead on a worker thread, so its tick does not wait
    for the drawing.

    `latest()` returns the newest delivered picture; what a run sees depends only on robot
    time, never on how fast the worker was. A due picture the worker has not begun is drawn in
    the tick instead, and one it is drawing is waited for (never drawn twice); `late` counts the
    pictures drawn in the tick (all of them for a consumer that looks now and then), `taken`
    the pictures taken.
    `longest_latest_s` is the longest a call to latest() took (wall clock, s).
    """

    MAX_PENDING = 64
    IDLE_S = 1.0
    """Robot time after the last `latest()` call for which pictures are still taken, s."""

    def __init__(
        self,
        snapshot: Callable[[], Any],
        render: Callable[[Any], np.ndarray],
        clock: Clock,
        *,
        rate_hz: float = 30.0,
        latency_s: float = 0.0,
    ):
        if not rate_hz > 0:
            raise CameraError(f"camera: rate_hz must be > 0, got {rate_hz}")
        if not latency_s >= 0:
            raise CameraError(f"camera: latency_s must be >= 0, got {latency_s}")
        self.snapshot = snapshot
        self.render = render
        self.clock = clock
        self.period_s = 1.0 / rate_hz
        self.latency_s = float(latency_s)
        self.taken = 0
        self.late = 0
        self.longest_latest_s = 0.0
        self._next_s: float | None = None
        # (taken at s, number, scene, the worker's render or None)
        self._pending: deque[tuple[float, int, Any, Future | None]] = deque()
        self._delivered: Frame | None = None
        self._looked_s = -math.inf
        self._last_taken_s = -math.inf
        self._streak = 0
        self._wanted_until_s = -math.inf
        self._worker: ThreadPoolExecutor | None = None

    def poll(self) -> None:
        now = float(self.clock())
        if now > self._wanted_until_s:
            return  # nobody is looking
        if self._next_s is None:
            self._next_s = now
        if now < self._next_s:
            return
        # A picture now (the world as it is now); after a gap longer than a period in robot
        # time the schedule starts again from now instead of taking a burst.
        self._next_s += self.period_s
        if self._next_s <= now:
            self._next_s = now + self.period_s
        self.taken += 1
        scene = self.snapshot()
        # A consumer that looked since each of the last two pictures looks at every one.
        self._streak = self._streak + 1 if self._looked_s > self._last_taken_s else 0
        self._last_taken_s = now
        job = self._draw_ahead(scene) if self._streak >= 2 else None
        self._pending.append((now, self.taken, scene, job))
        while len(self._pending) > self.MAX_PENDING:
            _cancel(self._pending.popleft()[3])

    def _draw_ahead(self, scene: Any) -> Future:
        if self._worker is None:
            self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="arborist-camera")
        return self._worker.submit(self.render, scene)

    def latest(self) -> Frame | None:
        started = time.perf_counter()
        now = float(self.clock())
        self._looked_s = now
        self._wanted_until_s = now + max(self.IDLE_S, 2 * (self.latency_s + self.period_s))
        due = None
        while self._pending and self._pending[0][0] + self.latency_s <= now + 1e-9:
            if due is not None:
                _cancel(due[3])
            due = self._pending.popleft()
        if due is not None:
            taken_s, number, scene, job = due
            if job is not None and not job.cancel():  # drawn or being drawn: take it
                image = job.result()
            else:
                self.late += 1
                image = self.render(scene)
            self._delivered = Frame(image, taken_s, number)
        self.longest_latest_s = max(self.longest_latest_s, time.perf_counter() - started)
        return self._delivered

    def close(self) -> None:
        for entry in self._pending:
            _cancel(entry[3])
        self._pending.clear()
        if self._worker is not None:
            self._worker.shutdown(wait=True, cancel_futures=True)


def _cancel(job: Future | None) -> None:
    if job is not None:
        job.cancel()


def open_frames(
    spec: int | str | Path,
    *,
    clock: Clock,
    world: Any = None,
    camera_file: str | Path | None = None,
    seed: int = 0,
    rate_hz: float = 30.0,
    latency_s: float = 0.0,
) -> FrameSource:
    """The frame source for a camera spec (as open_camera takes); see the module docstring.

    rate_hz and latency_s apply to the simulated camera (its pictures per second of robot
    time, and how long after being taken each is delivered, s).
    """
    if isinstance(spec, str) and spec == "sim":
        camera = open_camera(spec, world=world, camera_file=camera_file, seed=seed)
        return ScheduledCapture(
            camera.snapshot, camera.render, clock, rate_hz=rate_hz, latency_s=latency_s
        )
    source = open_camera(spec)
    if isinstance(source, VideoCaptureSource) and not Path(str(source.target)).is_file():
        return FrameGrabber(source, clock)
    return PolledFrames(source, clock)
