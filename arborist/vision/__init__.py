"""arborist.vision: find, locate and track coloured objects from a camera.

Pipeline: a camera source (`open_camera`) gives BGR frames; a `Detector` segments them by colour
(one HSV conversion per frame) and maps each blob to the table through a `Calibration`
(`calibrate` / `load_calibration`); a `Tracker` keeps IDs and velocities across frames.

Names are imported on first use (PEP 562 `__getattr__`), so that a module needing only the colour
table does not pay for OpenCV and scipy at start-up.
"""

from __future__ import annotations

from arborist.lazy import lazy_exports

_SOURCES = {
    "arborist.vision.board": ("Checkerboard",),
    "arborist.vision.calibration": ("Calibration", "calibrate", "find_board", "normalise_corners"),
    "arborist.vision.camera_file": ("load_calibration", "parse_calibration", "save_calibration"),
    "arborist.vision.camera_model": ("PinholeCamera",),
    "arborist.vision.colours": (
        "BUILTIN_COLOURS",
        "DEFAULT_COLOURS",
        "ColourRange",
        "colour_from_mapping",
    ),
    "arborist.vision.errors": (
        "CalibrationError",
        "CameraError",
        "EndOfStreamError",
        "VisionError",
    ),
    "arborist.vision.locate": ("Detection", "Detector"),
    "arborist.vision.segment": ("Blob", "Segmenter"),
    "arborist.vision.sources": (
        "CameraSource",
        "ImageFolderSource",
        "VideoCaptureSource",
        "open_camera",
    ),
    "arborist.vision.tracking": ("Track", "Tracker"),
}
_MODULE_OF = {name: module for module, names in _SOURCES.items() for name in names}

__all__ = sorted(_MODULE_OF)


__getattr__, __dir__ = lazy_exports(__name__, _MODULE_OF, globals())
