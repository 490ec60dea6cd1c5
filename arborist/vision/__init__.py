"""arborist.vision: find, locate and track coloured objects from a camera.

Pipeline: a camera source (`open_camera`) gives BGR frames; a `Detector` segments them by colour
(one HSV conversion per frame) and maps each blob to the table through a `Calibration`
(`calibrate` / `load_calibration`); a `Tracker` keeps IDs and velocities across frames.
"""

from arborist.vision.board import Checkerboard
from arborist.vision.calibration import Calibration, calibrate, find_board, normalise_corners
from arborist.vision.camera_file import load_calibration, parse_calibration, save_calibration
from arborist.vision.camera_model import PinholeCamera
from arborist.vision.colours import (
    BUILTIN_COLOURS,
    DEFAULT_COLOURS,
    ColourRange,
    colour_from_mapping,
)
from arborist.vision.errors import CalibrationError, CameraError, EndOfStreamError, VisionError
from arborist.vision.locate import Detection, Detector
from arborist.vision.segment import Blob, Segmenter
from arborist.vision.sources import (
    CameraSource,
    ImageFolderSource,
    VideoCaptureSource,
    open_camera,
)
from arborist.vision.tracking import Track, Tracker

__all__ = [
    "BUILTIN_COLOURS",
    "DEFAULT_COLOURS",
    "Blob",
    "Calibration",
    "CalibrationError",
    "CameraError",
    "CameraSource",
    "Checkerboard",
    "ColourRange",
    "Detection",
    "Detector",
    "EndOfStreamError",
    "ImageFolderSource",
    "PinholeCamera",
    "Segmenter",
    "Track",
    "Tracker",
    "VideoCaptureSource",
    "VisionError",
    "calibrate",
    "colour_from_mapping",
    "find_board",
    "load_calibration",
    "normalise_corners",
    "open_camera",
    "parse_calibration",
    "save_calibration",
]
