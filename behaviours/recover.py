"""`recover`: route a child's failure by its reason code (retry, skip, fail, or a handler).

    recover:
      attempts: 3                      # tries of the child in all (0: only the retry counts)
      on: {grasp_missed: retry(2), unreachable: skip, dropped: {subtree: relocate}}
      child: {subtree: pick}

The mission loader parses and checks it (arborist.mission.recover): every code named must be
one the child can fail with. At run time the code is the newest failure recorded below the
child (arborist.behaviours.failures.latest_failure); a code with no entry fails the recover.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import msgspec
import py_trees
from arborist.behaviours.failures import latest_failure
from py_trees.common import Status

RETRY, SKIP, FAIL, RUN = "retry", "skip", "fail", "run"


class Action(msgspec.Struct, frozen=True):
    """What a code leads to: retry (up to `times` more tries), skip (succeed), fail, or run
    handler number `handler` (its outcome is the recover's outcome)."""

    kind: str
    times: int = 0
    handler: int = -1

    def __str__(self) -> str:
        if self.kind == RETRY:
            return f"retry({self.times})"
        if self.kind == RUN:
            return f"handler {self.handler + 1}"
        return self.kind


class Recover(py_trees.composites.Composite):
    """Run the child; on failure, act on its reason code (see the module docstring).

    Children: the child first, then the handler nodes the actions name.
    """

    def __init__(
        self,
        name: str,
        child: py_trees.behaviour.Behaviour,
        actions: Mapping[str, Action],
        handlers: Sequence[py_trees.behaviour.Behaviour] = (),
        attempts: int = 0,
    ):
        super().__init__(name=name, children=[child, *handlers])
        self.child = child
        self.actions = dict(actions)
        self.attempts = attempts
        self.active: py_trees.behaviour.Behaviour = child
        self.retries: dict[str, int] = {}
        self.tries = 1
        self.codes: list[str] = []

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            for node in self.children:
                if node.status != Status.INVALID:
                    node.stop(Status.INVALID)
            self.active, self.retries, self.tries, self.codes = self.child, {}, 1, []
        self.current_child = self.active
        yield from self.active.tick()
        status = self.active.status
        if self.active is self.child and status == Status.FAILURE:
            status = self._route()
        if status != Status.RUNNING:
            self.stop(status)
        self.status = status
        yield self

    def _route(self) -> Status:
        code, node = latest_failure(self.child)
        self.codes.append(code)
        action = self.actions.get(code)
        where = f"{node.name} failed with '{code}'"
        if action is None or action.kind == FAIL:
            self.feedback_message = f"{where}: no recovery"
            return Status.FAILURE
        if action.kind == SKIP:
            self.feedback_message = f"{where}: skipped"
            return Status.SUCCESS
        if action.kind == RUN:
            self.active = self.children[1 + action.handler]
            self.feedback_message = f"{where}: running {self.active.name}"
            return Status.RUNNING
        used = self.retries.get(code, 0)
        if used >= action.times or (self.attempts and self.tries >= self.attempts):
            self.feedback_message = f"{where}: gave up after {self.tries} tries"
            return Status.FAILURE
        self.retries[code] = used + 1
        self.tries += 1
        self.feedback_message = f"{where}: try {self.tries}"
        return Status.RUNNING
