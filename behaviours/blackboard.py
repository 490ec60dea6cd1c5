"""Blackboard nodes: `check` compares a key with a value, `exists` tests a key, `set` writes one."""

from __future__ import annotations

import operator
from collections.abc import Callable
from typing import Any

from arborist.behaviours.node import Node
from arborist.behaviours.params import Input, Output, Param
from py_trees.common import Status

OPERATORS: dict[str, Callable[[Any, Any], bool]] = {
    "==": operator.eq,
    "!=": operator.ne,
    "<": operator.lt,
    "<=": operator.le,
    ">": operator.gt,
    ">=": operator.ge,
    "in": lambda left, right: left in right,
    "contains": lambda left, right: right in left,
}


def compare(left: Any, op: str, right: Any, where: str) -> bool:
    """Apply a comparison operator; a TypeError names the node, operator and both values."""
    try:
        return bool(OPERATORS[op](left, right))
    except TypeError as error:
        raise TypeError(f"{where}: cannot evaluate {left!r} {op} {right!r}: {error}") from None


class Check(Node):
    """Succeed when the blackboard value `key` compares true with `value` (`op`), else fail."""

    type_name = "check"
    key = Input(object, required=True, doc="the blackboard key to test")
    op = Param(str, "==", choices=tuple(OPERATORS), doc="comparison: key <op> value")
    value = Param(object, True, doc="the value to compare with")

    def update(self) -> Status:
        current = self.key
        where = f"node '{self.name}' (check {self.keys['key']})"
        if compare(current, self.op, self.value, where):
            self.feedback_message = f"{self.keys['key']} = {current!r}"
            return Status.SUCCESS
        self.feedback_message = f"{self.keys['key']} = {current!r}, not {self.op} {self.value!r}"
        return Status.FAILURE


class Exists(Node):
    """Succeed when the blackboard holds a value under `key`, else fail."""

    type_name = "exists"
    key = Input(object, required=True, doc="the blackboard key to look for")

    def update(self) -> Status:
        return Status.SUCCESS if self.has("key") else Status.FAILURE


class Set(Node):
    """Write `value` under the blackboard key `key` and succeed."""

    type_name = "set"
    key = Output(object, required=True, doc="the blackboard key to write")
    value = Param(object, doc="the value to store")

    def update(self) -> Status:
        self.key = self.value
        return Status.SUCCESS
