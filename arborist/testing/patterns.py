"""Matching recorded sequences against what a test expects.

A status pattern is a list of statuses where `...` (Ellipsis) stands for any run of statuses,
including none: `[RUNNING, ..., SUCCESS]` matches every sequence that starts RUNNING and ends
SUCCESS. Names are matched in order as a subsequence: `["detect", "grasp"]` is visited by
`detect, approach, grasp`.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Hashable, Iterable, Sequence
from typing import Any

from py_trees.common import Status

__all__ = ["as_status", "collapse", "first_missing", "matches", "pattern_text"]


def as_status(value: Status | str) -> Status:
    """A py_trees Status from a Status or its name ('success', 'RUNNING'); ValueError otherwise."""
    if isinstance(value, Status):
        return value
    if isinstance(value, str):
        try:
            return Status[value.strip().upper()]
        except KeyError:
            pass
    names = ", ".join(s.name for s in Status)
    raise ValueError(f"not a node status: {value!r} (expected one of {names}, or ...)")


def collapse(items: Iterable[Hashable]) -> list[Any]:
    """The items with consecutive repeats removed: [R, R, S, S] -> [R, S]."""
    out: list[Any] = []
    for item in items:
        if not out or out[-1] != item:
            out.append(item)
    return out


def matches(actual: Sequence[Any], pattern: Sequence[Any]) -> bool:
    """Whether `actual` matches `pattern`, where `...` in the pattern matches any run of items.

    Linear-space dynamic programming over the pattern, so long recordings stay cheap.
    """
    # reach[j]: the first j pattern items can match the actual items seen so far.
    reach = [True] + [False] * len(pattern)
    for j, want in enumerate(pattern):
        reach[j + 1] = reach[j] and want is Ellipsis
    for item in actual:
        new = [False] * (len(pattern) + 1)
        for j, want in enumerate(pattern):
            if want is Ellipsis:
                new[j + 1] = new[j] or reach[j + 1]
            else:
                new[j + 1] = reach[j] and want == item
        reach = new
    return reach[-1]


def first_missing(
    actual: Sequence[Any],
    wanted: Sequence[Any],
    same: Callable[[Any, Any], bool] = operator.eq,
) -> int | None:
    """Index in `wanted` of the first item not found in order in `actual`; None if all are.

    `same(actual_item, wanted_item)` decides a match (equality by default).
    """
    position = 0
    for index, want in enumerate(wanted):
        while position < len(actual) and not same(actual[position], want):
            position += 1
        if position == len(actual):
            return index
        position += 1
    return None


def pattern_text(items: Iterable[Any]) -> str:
    """'[RUNNING, ..., SUCCESS]': statuses by name, Ellipsis as '...'."""
    parts = []
    for item in items:
        if item is Ellipsis:
            parts.append("...")
        elif isinstance(item, Status):
            parts.append(item.name)
        else:
            parts.append(str(item))
    return "[" + ", ".join(parts) + "]"
