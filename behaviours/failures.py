"""Why a node failed: a machine-readable reason code beside the text.

A node class declares the codes it can fail with (`failure_codes = ("unreachable",)`) and fails
through `self.fail(text, code=...)`; a node that returns FAILURE without a code fails with the
generic `failed`. Every failure is stamped in order, so a decorator above (`recover:`) can find
why its child failed: the newest failure among the nodes below it (`latest_failure`).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable
from typing import Any

from py_trees.common import Status

GENERIC = "failed"
"""The code of a failure that gave none; every node can produce it."""
TIMEOUT = "timeout"
CONDITION = "condition"
"""The code of a node failed by its `failure_if` or stopped by its `while`."""
CODE_PATTERN = re.compile(r"^[a-z][a-z0-9_]*$")

_stamps = itertools.count(1)


def next_stamp() -> int:
    """A number larger than every earlier failure's."""
    return next(_stamps)


def check_codes(codes: Iterable[Any]) -> str | None:
    """What is wrong with a class's `failure_codes` declaration, or None."""
    for code in codes:
        if not isinstance(code, str) or not CODE_PATTERN.match(code):
            return f"failure_codes: {code!r} is not a code like 'grasp_missed'"
    return None


def latest_failure(behaviour: Any) -> tuple[str, Any]:
    """(code, node) of the newest failure in `behaviour`'s subtree that still shows FAILURE;
    (GENERIC, behaviour) when no node below recorded one (a plain py_trees node failed)."""
    best, best_stamp = None, 0
    for node in behaviour.iterate():
        stamp = getattr(node, "failure_stamp", 0)
        if stamp > best_stamp and node.status is Status.FAILURE:
            best, best_stamp = node, stamp
    if best is None:
        return GENERIC, behaviour
    return best.failure_code or GENERIC, best
