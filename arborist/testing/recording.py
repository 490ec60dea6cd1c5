"""What a test harness records per tick: every node visit, with its status, in tick order.

The engine's Runner counts statuses per node; `VisitRecorder` turns the change in those counts
across one tick into `Visit` rows, in tree order within the tick (a parent before its children,
left to right), so tests can ask for a node's status sequence or the order nodes started in.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any

import py_trees
from py_trees.common import Status

from arborist.mission.errors import suggest

__all__ = ["Visit", "VisitRecorder", "node_label"]


@dataclass(frozen=True)
class Visit:
    """One tick of one node: tick number, robot time since the run started (s), node, status."""

    tick: int
    time_s: float
    name: str
    type: str
    where: str
    status: Status
    message: str
    node_id: Any = field(default=None, repr=False, compare=False)

    def __str__(self) -> str:
        message = f" - {self.message}" if self.message else ""
        where = f"tick {self.tick} t={self.time_s:.3f}s"
        return f"{where} {self.name} [{self.type}] {self.status.name}{message}"


def node_label(node: py_trees.behaviour.Behaviour) -> tuple[str, str, str]:
    """(name, type, file:line:col) of a built node."""
    return (
        node.name,
        getattr(node, "arborist_type", type(node).__name__),
        getattr(node, "arborist_mark", ""),
    )


def _pre_order(node: py_trees.behaviour.Behaviour) -> Iterator[py_trees.behaviour.Behaviour]:
    yield node
    for child in node.children:
        yield from _pre_order(child)


class VisitRecorder:
    """Turns the Runner's cumulative status counts into per-tick `Visit` rows."""

    def __init__(self, root: py_trees.behaviour.Behaviour):
        self.order = list(_pre_order(root))  # parents before children, left to right
        self.visits: list[Visit] = []
        self._seen: dict[Any, dict[Status, int]] = {}
        self._tally: dict[tuple[str, Status], int] = {}

    def record(self, tick: int, time_s: float, counts: dict[Any, dict[Status, int]]) -> None:
        """Append the visits of the tick just run, given the Runner's counts after it."""
        for node in self.order:
            now = counts.get(node.id)
            if not now:
                continue
            before = self._seen.get(node.id, {})
            new = {status: n - before.get(status, 0) for status, n in now.items()}
            if not any(new.values()):
                continue
            name, kind, where = node_label(node)
            message = str(node.feedback_message or "")
            # A node ticked twice in one tick (a loop re-ticking its child) ends on its status.
            for status in sorted(new, key=lambda s: s is node.status):
                for _ in range(new[status]):
                    self.visits.append(
                        Visit(tick, time_s, name, kind, where, status, message, node.id)
                    )
                for label in {name, kind}:
                    self._tally[label, status] = self._tally.get((label, status), 0) + new[status]
            self._seen[node.id] = dict(now)

    def count(self, node: str, status: Status) -> int:
        """How many ticks nodes named or typed `node` returned `status` (kept as ticks run)."""
        return self._tally.get((node, status), 0)

    def names(self) -> set[str]:
        """Every node name and type in the tree, for lookups and suggestions."""
        found: set[str] = set()
        for node in self.order:
            name, kind, _ = node_label(node)
            found.update((name, kind))
        return found

    def of(self, node: str) -> list[Visit]:
        """The visits of every node whose name or type is `node`; KeyError if none exists."""
        self.check_node(node)
        return [v for v in self.visits if node in (v.name, v.type)]

    def check_node(self, node: str) -> None:
        """KeyError (with a suggestion and the known names) if no node has this name or type."""
        known = self.names()
        if node not in known:
            raise KeyError(
                f"no node named or typed '{node}' in the tree{suggest(node, known)}; "
                f"nodes: {', '.join(sorted(known))}"
            )

    def entries(self, nodes: Iterable[str] | None = None) -> list[Visit]:
        """Visits that start a node (its first tick, or the first after it finished)."""
        wanted = set(nodes) if nodes is not None else None
        running: set[Any] = set()
        out = []
        for visit in self.visits:
            key = visit.node_id
            if key not in running:
                if wanted is None or visit.name in wanted or visit.type in wanted:
                    out.append(visit)
            if visit.status is Status.RUNNING:
                running.add(key)
            else:
                running.discard(key)
        return out
