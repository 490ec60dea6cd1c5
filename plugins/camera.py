"""The `camera:` mission section: where frames come from and how pixels map to the table.

    camera: cameras/sim_calibration.yaml          # a calibration file; the simulated camera
    camera:
      source: sim                                 # sim | a camera index | /dev/videoN | a file
      model: cameras/sim.yaml                     # sim only: intrinsics, pose, render settings
      calibration: cameras/sim_calibration.yaml   # from `arborist calibrate camera`
      colours: {red: {hue_deg: [340, 20]}}        # extra colours besides the built-in ones
      rate_hz: 30                                 # sim only: pictures per second, robot time
      latency_s: 0.1                              # sim only: delay before a picture arrives, s
      max_age_s: 0.5                              # oldest frame a skill may use, s

Paths are relative to the mission. The resource (`context.resource("camera")`) is a `CameraRig`:
`frame()` gives the newest `Frame` (image, capture time in robot time, number) or None and
never waits (arborist.vision.sources.open_frames: a capture thread for a live camera, pictures
taken in robot time for the sim camera), `detector(...)` a Detector with the calibration, the
colours and the world's workspace as the detection region.
"""

from __future__ import annotations

import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from arborist.mission import Scope, Section
from arborist.vision import (
    BUILTIN_COLOURS,
    CalibrationError,
    ColourRange,
    VisionError,
    colour_from_mapping,
    load_calibration,
)
from arborist.vision.errors import CameraError

if TYPE_CHECKING:  # OpenCV's Detector and sources are imported when a run first uses them
    from arborist.vision import Detector
    from arborist.vision.sources import Frame

__all__ = ["CAMERA", "CameraRig", "check_camera"]

_FIELDS = ("source", "model", "calibration", "colours", "rate_hz", "latency_s", "max_age_s")
_NUMBERS = {"rate_hz": (1.0, 1000.0), "latency_s": (0.0, 10.0), "max_age_s": (0.001, 60.0)}
DEFAULT_RATE_HZ = 30.0
DEFAULT_MAX_AGE_S = 0.5


def _as_mapping(value: Any) -> dict[str, Any]:
    return {"calibration": value} if isinstance(value, str) else dict(value)


def _resolve(path: str, base_dir: Path) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else (base_dir / p).resolve()


def check_camera(value: Any, scope: Scope) -> None:
    """Report a bad source, unreadable model or calibration files and bad colour thresholds."""
    if not isinstance(value, str | dict):
        scope.error("camera: expected a calibration file or a mapping (source, calibration, ...)")
        return
    data = _as_mapping(value)
    for key in data:
        if key not in _FIELDS:
            scope.error(f"camera: unknown field '{key}'; expected {', '.join(_FIELDS)}", key)
    source = data.get("source", "sim")
    problem = source_problem(source, scope.base_dir)
    if problem:
        scope.error(f"camera: source: {problem}", "source")
    at = () if isinstance(value, str) else ("calibration",)
    calibration = data.get("calibration")
    if not isinstance(calibration, str):
        scope.error("camera: needs 'calibration' (a file from `arborist calibrate camera`)", *at)
    else:
        try:
            load_calibration(_resolve(calibration, scope.base_dir))
        except (CalibrationError, OSError) as error:
            scope.error(f"camera: calibration: {error}", *at)
    if source == "sim" and "model" in data:
        from arborist.world import WorldError, load_sim_camera

        model = data["model"]
        try:
            if not isinstance(model, str):
                raise WorldError(f"expected a path, got {model!r}")
            load_sim_camera(_resolve(model, scope.base_dir))
        except (WorldError, OSError) as error:
            scope.error(f"camera: model: {error}", "model")
    for key, (low, high) in _NUMBERS.items():
        if key not in data:
            continue
        number = data[key]
        if (
            isinstance(number, bool)
            or not isinstance(number, int | float)
            or not low <= number <= high
        ):
            scope.error(
                f"camera: {key}: expected a number from {low:g} to {high:g}, got {number!r}", key
            )
        elif key in ("rate_hz", "latency_s") and source != "sim":
            scope.error(f"camera: {key} is a setting of the simulated camera (source: sim)", key)
    colours = data.get("colours", {})
    if not isinstance(colours, dict):
        scope.error("camera: colours: expected a mapping name -> {hue_deg, ...}", "colours")
        return
    for name, thresholds in colours.items():
        try:
            colour_from_mapping(str(name), thresholds)
        except VisionError as error:
            scope.error(f"camera: {error}", "colours", name)


#: The highest camera index accepted (OpenCV's backends count a few dozen at most).
MAX_CAMERA_INDEX = 63


def source_problem(source: Any, base_dir: Path) -> str | None:
    """What is wrong with a camera source, as far as can be checked without opening it (an
    index in 0..MAX_CAMERA_INDEX, a device that exists, a file or folder that exists), or None.
    OpenCV never sees a negative index (some backends crash on one)."""
    if isinstance(source, bool) or not isinstance(source, str | int):
        return f"expected 'sim', an index or a path, got {source!r}"
    if isinstance(source, str) and source.strip().lstrip("+-").isdigit():
        source = int(source)
    if isinstance(source, int):
        if not 0 <= source <= MAX_CAMERA_INDEX:
            return f"a camera index is 0..{MAX_CAMERA_INDEX}, got {source}"
        return None
    if source == "sim":
        return None
    from arborist.mission.load import user_path

    path = user_path(source, base_dir) if not source.startswith("/dev/") else Path(source)
    if isinstance(path, str):
        return f"{source[:80]!r}: {path}"
    try:
        info = path.stat()
    except OSError as error:
        return f"{path}: cannot open it: {error.strerror or error}"
    if source.startswith("/dev/"):
        if not stat.S_ISCHR(info.st_mode):
            return f"{path} is not a camera device"
    elif not (stat.S_ISREG(info.st_mode) or stat.S_ISDIR(info.st_mode)):
        return f"{path} is neither a video file nor an image folder"
    return None


@dataclass
class CameraRig:
    """A camera's frames (opened at the first tick), its calibration and the colours to look for.

    `frame()` is the newest Frame or None, at once; `max_age_s` is the oldest a skill may use.
    """

    source: Any
    calibration: Any
    colours: tuple[ColourRange, ...]
    model_path: Path | None = None
    seed: int = 0
    context: Any = None
    rate_hz: float = DEFAULT_RATE_HZ
    latency_s: float = 0.0
    max_age_s: float = DEFAULT_MAX_AGE_S
    _frames: Any = field(default=None, repr=False)

    def open(self) -> None:
        """Open the source now (the skills' setup() does, so the first tick does not pay for
        it); once the world exists."""
        self._open()

    def _open(self) -> Any:
        if self._frames is None:
            from arborist.vision.sources import open_frames

            world = self.context.resources.get("world") if self.context is not None else None
            self._frames = open_frames(
                self.source, clock=self.context.now, world=world, camera_file=self.model_path,
                seed=self.seed, rate_hz=self.rate_hz, latency_s=self.latency_s,
            )  # fmt: skip
        return self._frames

    def poll(self) -> None:
        """Before every tick: the simulated camera takes the pictures that are due."""
        self._open().poll()

    def frame(self) -> Frame | None:
        """The newest frame (image, capture time in robot time, number), or None yet; never
        waits for the camera."""
        return self._open().latest()

    @property
    def capture(self) -> Any:
        """The opened frame source (arborist.vision.sources: ScheduledCapture for the sim,
        FrameGrabber for a live camera, PolledFrames for files), or None before it opens."""
        return self._frames

    def read(self) -> np.ndarray:
        """The newest frame's image; CameraError if there is none yet."""
        frame = self.frame()
        if frame is None:
            raise CameraError(f"camera {self.source!r}: no frame yet")
        return frame.image

    def detector(
        self, colours: list[str] | None = None, *, object_height_m: float = 0.03
    ) -> Detector:
        """A Detector for these colours (default: all), limited to the world's workspace."""
        from arborist.vision import Detector

        known = {c.name: c for c in self.colours}
        # a colour named twice is looked for once (the detector wants unique names)
        chosen = [known[c] for c in dict.fromkeys(colours)] if colours else list(self.colours)
        world = self.context.resources.get("world") if self.context is not None else None
        region = world.workspace if world is not None else None
        return Detector(self.calibration, chosen, object_height_m=object_height_m, region=region)

    def close(self) -> None:
        """Close the source (and its capture thread) if it was opened."""
        if self._frames is not None:
            self._frames.close()
            self._frames = None


def build_camera(value: Any, context: Any) -> CameraRig:
    """The camera rig for a run (the source opens at the first frame, after the world exists)."""
    base_dir = Path(context.mission.path).resolve().parent
    data = _as_mapping(value)
    source = data.get("source", "sim")
    if isinstance(source, str) and source.strip().isdigit():
        source = int(source)
    if isinstance(source, str) and source != "sim":
        source = str(_resolve(source, base_dir)) if not source.startswith("/dev/") else source
    colours = dict(BUILTIN_COLOURS)
    for name, thresholds in data.get("colours", {}).items():
        colours[str(name)] = colour_from_mapping(str(name), thresholds)
    model = data.get("model")
    rig = CameraRig(
        source=source,
        calibration=load_calibration(_resolve(data["calibration"], base_dir)),
        colours=tuple(colours.values()),
        model_path=_resolve(model, base_dir) if model else None,
        seed=context.seed,
        context=context,
        rate_hz=float(data.get("rate_hz", DEFAULT_RATE_HZ)),
        latency_s=float(data.get("latency_s", 0.0)),
        max_age_s=float(data.get("max_age_s", DEFAULT_MAX_AGE_S)),
    )
    context.tick_hooks.append(rig.poll)
    context.closers.append(rig.close)
    return rig


CAMERA = Section(
    "camera",
    "the camera: source (sim, index, device, file), sim model, calibration, extra colours",
    validate=check_camera,
    build=build_camera,
    schema={"type": ["string", "object"]},
)
