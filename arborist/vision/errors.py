"""Errors raised by arborist.vision; each message names the source, file or field at fault."""

from __future__ import annotations


class VisionError(ValueError):
    """Base class of every vision error."""


class CameraError(VisionError):
    """A camera source cannot be opened or read (the message names the source)."""


class EndOfStreamError(CameraError):
    """A finite source (video file, image folder) has no more frames."""


class CalibrationError(VisionError):
    """A calibration cannot be computed, or a calibration/camera file is malformed."""
