"""Camera sources behind one small interface: read() -> BGR frame, close(), context manager.

`open_camera(spec)` picks the source: "sim" (the simulated camera, needs a world), an index or a
device path (OpenCV VideoCapture), a video file, or a folder of images.
"""

from __future__ import annotations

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
