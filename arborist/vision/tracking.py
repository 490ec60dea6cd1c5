"""Multi-object tracking on the table (seed 2.2.7.1): persistent IDs and a velocity per track.

Each frame's detections are assigned to the tracks' predicted positions by minimum total distance
(scipy's linear_sum_assignment), only within the same colour and within a gate. Tracks are
alpha-beta filtered (position and velocity), coast on their velocity when missed, and are dropped
after `max_lost_frames` misses; unmatched detections start new tracks.

scipy.optimize takes about 0.4 s to import, so it is imported on first use (or by `preload`),
not when this module loads.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING

import msgspec
import numpy as np

from arborist.vision.errors import VisionError

if TYPE_CHECKING:
    from arborist.vision.locate import Detection

_FORBIDDEN = 1e6


def preload() -> None:
    """Import the assignment solver now (about 0.4 s), e.g. in a node's setup, so that the first
    `Tracker.update` inside a tick does not stall on it."""
    import scipy.optimize  # noqa: F401


class Track(msgspec.Struct):
    """A tracked object: id, colour, filtered position (m), velocity (m/s), misses, age (frames)."""

    id: int
    colour: str
    position_m: np.ndarray
    velocity_m_s: np.ndarray = msgspec.field(default_factory=lambda: np.zeros(2))
    lost_frames: int = 0
    age_frames: int = 1
    last_seen_s: float = 0.0

    def predict(self, dt_s: float) -> np.ndarray:
        """Where the track is expected after dt_s, m."""
        return self.position_m + self.velocity_m_s * dt_s


class Tracker:
    """Keeps IDs for detections across frames.

    gate_m: the furthest a detection may be from a track's prediction to continue it.
    max_lost_frames: consecutive misses after which a track is dropped.
    alpha, beta: filter gains for position and velocity (0 < alpha <= 1, 0 <= beta <= 2).
    """

    def __init__(
        self,
        *,
        gate_m: float = 0.03,
        max_lost_frames: int = 5,
        alpha: float = 0.7,
        beta: float = 0.3,
    ) -> None:
        if not (gate_m > 0 and max_lost_frames >= 0 and 0 < alpha <= 1 and 0 <= beta <= 2):
            raise VisionError(
                f"tracker: need gate_m > 0, max_lost_frames >= 0, 0 < alpha <= 1, 0 <= beta <= 2; "
                f"got {gate_m}, {max_lost_frames}, {alpha}, {beta}"
            )
        self.gate_m = gate_m
        self.max_lost_frames = max_lost_frames
        self.alpha = alpha
        self.beta = beta
        self.tracks: list[Track] = []
        self._ids = itertools.count(1)
        self._time_s: float | None = None

    def track(self, track_id: int) -> Track | None:
        """The live track with this id, or None if it was dropped."""
        return next((t for t in self.tracks if t.id == track_id), None)

    def update(self, detections: Sequence[Detection], time_s: float) -> list[Track]:
        """Feed one frame's detections taken at time_s (s); returns the live tracks."""
        dt = 0.0 if self._time_s is None else time_s - self._time_s
        if dt < 0:
            raise VisionError(f"tracker: time went backwards ({self._time_s} s -> {time_s} s)")
        self._time_s = time_s
        predicted = [t.predict(dt) for t in self.tracks]
        matched_tracks: set[int] = set()
        matched_dets: set[int] = set()
        if self.tracks and detections:
            cost = np.full((len(self.tracks), len(detections)), _FORBIDDEN)
            for i, track in enumerate(self.tracks):
                for j, det in enumerate(detections):
                    if det.colour == track.colour:
                        d = float(np.linalg.norm(det.position_m - predicted[i]))
                        if d <= self.gate_m:
                            cost[i, j] = d
            from scipy.optimize import linear_sum_assignment

            rows, cols = linear_sum_assignment(cost)
            for i, j in zip(rows, cols, strict=True):
                if cost[i, j] >= _FORBIDDEN:
                    continue
                self._correct(self.tracks[i], predicted[i], detections[j].position_m, dt, time_s)
                matched_tracks.add(i)
                matched_dets.add(j)
        survivors = []
        for i, track in enumerate(self.tracks):
            if i not in matched_tracks:
                track.position_m = predicted[i]
                track.lost_frames += 1
                track.age_frames += 1
                if track.lost_frames > self.max_lost_frames:
                    continue
            survivors.append(track)
        for j, det in enumerate(detections):
            if j not in matched_dets:
                survivors.append(
                    Track(next(self._ids), det.colour, det.position_m.copy(), last_seen_s=time_s)
                )
        self.tracks = survivors
        return list(self.tracks)

    def _correct(
        self, track: Track, predicted: np.ndarray, measured: np.ndarray, dt: float, time_s: float
    ) -> None:
        residual = measured - predicted
        track.position_m = predicted + self.alpha * residual
        if dt > 0:
            track.velocity_m_s = track.velocity_m_s + self.beta * residual / dt
        track.lost_frames = 0
        track.age_frames += 1
        track.last_seen_s = time_s
