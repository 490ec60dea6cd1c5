"""Interleaved rounds, shared by the benchmarks that compare a run without something ("off"),
with it ("on") and without it again ("ctl", the A/A control whose difference from "off" is the
noise floor). Not a benchmark itself: tests/test_bench_smoke.py skips files named `_*.py`."""

from __future__ import annotations

import statistics

SIDES = ("off", "on", "ctl")


def rotated(k: int, sides: tuple[str, ...] = SIDES) -> tuple[str, ...]:
    """The sides in round k's order, rotated one place a round, so that a slow drift of the
    machine's load falls on every side alike."""
    shift = k % len(sides)
    return sides[shift:] + sides[:shift]


def quartiles(values: list[float]) -> tuple[float, float]:
    """The first and third quartiles of values (the one value twice, for a single round)."""
    if len(values) < 2:
        return values[0], values[0]
    q = statistics.quantiles(values, n=4)
    return q[0], q[2]
