"""What a run's tree did over time: status spans per node and the cycle of each object."""

from __future__ import annotations

import bisect
from dataclasses import dataclass

from arborist.recording.reader import RunLog

CYCLE_STAGES = ("approach", "grasp", "weigh", "place")
"""The node types of an object's cycle, in order, for the per-object breakdown."""


@dataclass(frozen=True)
class Span:
    """A node held `status` from start_s to end_s (robot time, s)."""

    node: int
    status: str
    start_s: float
    end_s: float


def object_at(changes: list[tuple[float, str | None]], t_s: float) -> str | None:
    """The object being handled at robot time t_s, from the /tree/object changes."""
    times = [t for t, _ in changes]
    k = bisect.bisect_right(times, t_s) - 1
    return changes[k][1] if k >= 0 else None


def status_spans(log: RunLog) -> list[Span]:
    """Every node's statuses as spans, in time order; a status lasts until the node's next."""
    end = log.end_s
    last: dict[int, tuple[str, float]] = {}
    spans = []
    for event in log.tree_events:
        before = last.get(event.node)
        if before is not None:
            spans.append(Span(event.node, before[0], before[1], event.t_s))
        last[event.node] = (event.status, event.t_s)
    for node, (status, start) in last.items():
        spans.append(Span(node, status, start, max(end, start)))
    spans.sort(key=lambda s: (s.start_s, s.node))
    return spans


def object_cycles(log: RunLog, stages: tuple[str, ...] = CYCLE_STAGES) -> dict[str, dict]:
    """Seconds each object spent RUNNING in each stage's nodes (retries add up): {object:
    {stage: s}}, objects in the order first handled."""
    kinds = [str(n.get("type", "")) for n in log.layout]
    cycles: dict[str, dict[str, float]] = {}
    for span in status_spans(log):
        kind = kinds[span.node] if span.node < len(kinds) else ""
        if span.status != "RUNNING" or kind not in stages:
            continue
        obj = object_at(log.current_object, span.start_s)
        if obj is None:
            continue
        per = cycles.setdefault(obj, dict.fromkeys(stages, 0.0))
        per[kind] += span.end_s - span.start_s
    return cycles
