"""Step-response metrics: rise time, overshoot, settling time and steady-state error.

A step goes from `start` to `target` (rad) at t = 0; the response is sampled at times t (s).
Definitions, all relative to the commanded step of amplitude A = target - start:

- rise time: from the first time the response reaches 10 % of A to the first time it reaches 90 %
  (crossings found by linear interpolation between samples); None if it never reaches 90 %.
- overshoot: the largest excursion past the target, as a percentage of |A| (0 if none).
- settling time: the time after which the response stays within the band around the target until
  the end of the record; None if the last sample is outside it. The band is 2 % of |A|, but never
  narrower than `min_band_rad` (default 0.005 rad, about 3 encoder ticks of the RBE 3001 arm): for
  small steps a 2 % band would be narrower than the encoder can resolve.
- steady-state error: target minus the mean of the response over the final `final_window`
  fraction of the record (default the last 10 %), rad, signed like A.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_BAND_FRACTION = 0.02
DEFAULT_MIN_BAND_RAD = 0.005
DEFAULT_FINAL_WINDOW = 0.1


@dataclass(frozen=True)
class StepMetrics:
    """The figures of one step response; times in s, errors and band in rad."""

    rise_time_s: float | None
    overshoot_pct: float
    settling_time_s: float | None
    steady_state_error_rad: float
    peak_time_s: float | None
    band_rad: float
    step_rad: float

    @property
    def settled(self) -> bool:
        """Whether the response ended inside the settling band."""
        return self.settling_time_s is not None

    def as_row(self) -> dict[str, float | None]:
        """The figures as a flat mapping (for tables and CSV)."""
        return {
            "rise_time_s": self.rise_time_s,
            "overshoot_pct": self.overshoot_pct,
            "settling_time_s": self.settling_time_s,
            "steady_state_error_rad": self.steady_state_error_rad,
            "peak_time_s": self.peak_time_s,
            "band_rad": self.band_rad,
        }


def _first_crossing(t: np.ndarray, r: np.ndarray, level: float) -> float | None:
    """The first time the normalised response r reaches `level`, interpolated; None if never."""
    above = np.flatnonzero(r >= level)
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0:
        return float(t[0])
    r0, r1 = r[k - 1], r[k]
    fraction = (level - r0) / (r1 - r0)
    return float(t[k - 1] + fraction * (t[k] - t[k - 1]))


def settling_band(step_rad: float, band_fraction: float, min_band_rad: float) -> float:
    """The half-width of the settling band, rad: band_fraction of |step|, at least min_band_rad."""
    return max(band_fraction * abs(step_rad), min_band_rad)


def step_metrics(
    t_s: np.ndarray,
    q_rad: np.ndarray,
    start_rad: float,
    target_rad: float,
    *,
    band_fraction: float = DEFAULT_BAND_FRACTION,
    min_band_rad: float = DEFAULT_MIN_BAND_RAD,
    final_window: float = DEFAULT_FINAL_WINDOW,
) -> StepMetrics:
    """Metrics of a step from start_rad to target_rad commanded at t = 0 (see the module doc).

    t_s: strictly increasing sample times, s (samples before 0 are ignored); q_rad: the joint
    angle at those times. Raises ValueError on mismatched, empty or non-finite input.
    """
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    if t.ndim != 1 or q.shape != t.shape:
        raise ValueError(f"t_s and q_rad must be 1-D of equal length, got {t.shape} and {q.shape}")
    if not (np.isfinite(t).all() and np.isfinite(q).all()):
        raise ValueError("t_s and q_rad must be finite")
    if not (math.isfinite(start_rad) and math.isfinite(target_rad)):
        raise ValueError(f"start and target must be finite, got {start_rad}, {target_rad}")
    step = float(target_rad - start_rad)
    if step == 0.0:
        raise ValueError("the step is zero: start and target are equal")
    if not (0.0 <= band_fraction < 1.0 and min_band_rad >= 0.0 and 0.0 < final_window <= 1.0):
        raise ValueError(
            f"need 0 <= band_fraction < 1, min_band_rad >= 0, 0 < final_window <= 1; got "
            f"{band_fraction}, {min_band_rad}, {final_window}"
        )
    keep = t >= 0.0
    t, q = t[keep], q[keep]
    if t.size < 2:
        raise ValueError("need at least 2 samples at or after the step (t >= 0)")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t_s must be strictly increasing")

    r = (q - start_rad) / step  # normalised: 0 at the start, 1 at the target
    t10 = _first_crossing(t, r, 0.1)
    t90 = _first_crossing(t, r, 0.9)
    rise = None if t10 is None or t90 is None else t90 - t10

    peak_index = int(np.argmax(r))
    overshoot = max(0.0, float(r[peak_index]) - 1.0) * 100.0
    peak_time = float(t[peak_index]) if r[peak_index] > 1.0 else None

    band = settling_band(step, band_fraction, min_band_rad)
    outside = np.flatnonzero(np.abs(q - target_rad) > band)
    if outside.size == 0:
        settling: float | None = float(t[0])
    elif outside[-1] == t.size - 1:
        settling = None
    else:
        settling = float(t[outside[-1] + 1])

    span = t[-1] - t[0]
    tail = q[t >= t[-1] - final_window * span]
    steady = float(target_rad - tail.mean())
    return StepMetrics(
        rise_time_s=rise,
        overshoot_pct=overshoot,
        settling_time_s=settling,
        steady_state_error_rad=steady,
        peak_time_s=peak_time,
        band_rad=band,
        step_rad=step,
    )
