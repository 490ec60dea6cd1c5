"""Ticking at the declared rate: deadlines in the robot's clock, and what the run achieved.

The loop ticks at deadlines `start + k * period` (robot time). After a tick it sleeps until the
next deadline, so the tick's own duration is taken off the sleep (on the real board and the
realtime simulator; on the lockstep simulator a tick takes no robot time, so nothing changes
there). A tick whose work runs past the next deadline is *late*: the loop goes on at once (the
next pauses are shortened until it is back on schedule), and after falling more than
`CATCH_UP_PERIODS` periods behind it re-anchors instead of bursting to catch up.
`TickPacer.summary()` is what the run report records under `timing`.
"""

from __future__ import annotations

import time
from typing import Any

CATCH_UP_PERIODS = 3
"""How far behind (in periods) the loop still catches up; beyond, it starts again from now."""


class TickPacer:
    """Deadlines for one run's ticks, and the statistics of how they were kept."""

    def __init__(self, period_s: float, start_s: float):
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.period_s = float(period_s)
        self.deadline_s = float(start_s)
        self.first_s: float | None = None
        self.last_s = float(start_s)
        self.ticks = 0
        self.late = 0
        self.worst_overrun_s = 0.0
        self.work_total_s = 0.0
        self.work_max_s = 0.0
        self._work_start = 0.0
        self._tick_s = float(start_s)
        self._lag_s = 0.0

    def tick_started(self, now_s: float) -> None:
        """Call just before a tick, with the robot time."""
        if self.first_s is None:
            self.first_s = now_s
        self.last_s = self._tick_s = now_s
        # How late this tick started; never negative: an early start is only the clock's
        # resolution (the simulator's whole milliseconds), not time to give back.
        self._lag_s = max(0.0, now_s - self.deadline_s)
        self.ticks += 1
        self._work_start = time.perf_counter()

    def tick_ended(self, now_s: float) -> float:
        """Call after the tick; returns how long to sleep (robot time, s) until the next one."""
        work_s = time.perf_counter() - self._work_start
        self.work_total_s += work_s
        self.work_max_s = max(self.work_max_s, work_s)
        self.deadline_s += self.period_s
        pause_s = self.period_s - (now_s - self._tick_s) - self._lag_s
        if pause_s > 0.0:
            return pause_s
        self.late += 1
        self.worst_overrun_s = max(self.worst_overrun_s, -pause_s)
        if -pause_s > CATCH_UP_PERIODS * self.period_s:  # too far behind: start again from now
            self.deadline_s = now_s
            self._lag_s = 0.0
        return 0.0

    def achieved_hz(self) -> float | None:
        """Ticks per second of robot time between the first and the last tick, or None."""
        if self.first_s is None or self.ticks < 2 or self.last_s <= self.first_s:
            return None
        return (self.ticks - 1) / (self.last_s - self.first_s)

    def summary(self) -> dict[str, Any]:
        """The report's `timing`: declared and achieved rate (Hz), late ticks, worst overrun (s),
        and the wall-clock time the ticks took (mean and max, s)."""
        achieved = self.achieved_hz()
        return {
            "rate_hz": round(1.0 / self.period_s, 6),
            "achieved_hz": None if achieved is None else round(achieved, 4),
            "ticks": self.ticks,
            "late_ticks": self.late,
            "worst_overrun_s": round(self.worst_overrun_s, 6),
            "tick_wall_mean_s": round(self.work_total_s / self.ticks, 7) if self.ticks else 0.0,
            "tick_wall_max_s": round(self.work_max_s, 7),
        }
