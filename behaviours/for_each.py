"""`for_each`: run the child once per item of a blackboard list, the item under a key."""

from __future__ import annotations

from collections.abc import Iterator

import py_trees
from arborist.behaviours.node import DecoratorNode
from arborist.behaviours.params import Input, Output, Param
from py_trees.common import Status


class ForEach(DecoratorNode):
    """Run the child for each item of the list `items`, with the item stored under `as`.

    An empty list succeeds without ticking the child. When the child fails, `on_failure: stop`
    fails the loop; `skip` moves on to the next item and the loop succeeds at the end (the
    skipped count is in the feedback message).
    """

    type_name = "for_each"
    items = Input(list, required=True, doc="the list to iterate")
    item = Output(object, param="as", required=True, doc="where each item is put")
    on_failure = Param(str, "stop", choices=("stop", "skip"), doc="what a failed item does")

    def initialise(self) -> None:
        self._items = list(self.items)
        self._index = 0
        self.skipped = 0
        if self._items:
            self.item = self._items[0]

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
            if not self._items:
                self.feedback_message = "no items"
                self.stop(Status.SUCCESS)
                yield self
                return
        yield from self.decorated.tick()
        new_status = self.update()
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def update(self) -> Status:
        status = self.decorated.status
        if status == Status.RUNNING:
            self.feedback_message = f"item {self._index + 1} of {len(self._items)}"
            return Status.RUNNING
        if status == Status.FAILURE and self.params["on_failure"] == "stop":
            self.feedback_message = f"item {self._index + 1} of {len(self._items)} failed"
            return Status.FAILURE
        if status == Status.FAILURE:
            self.skipped += 1
        self._index += 1
        if self._index >= len(self._items):
            self.feedback_message = f"done, {self.skipped} skipped"
            return Status.SUCCESS
        self.item = self._items[self._index]
        return Status.RUNNING
