"""`succeed` and `fail`: fixed outcomes, to stub a branch or end a selector with a reason."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from arborist.behaviours.failures import GENERIC
from arborist.behaviours.node import Node
from arborist.behaviours.params import Param
from py_trees.common import Status


class Succeed(Node):
    """Succeed at once."""

    type_name = "succeed"

    def update(self) -> Status:
        return Status.SUCCESS


class Fail(Node):
    """Fail at once; `reason` becomes the failure reason in the run report, `code` its code."""

    type_name = "fail"
    reason = Param(str, "failed on purpose", doc="why, for the run report")
    code = Param(str, GENERIC, doc="the reason code, for `recover:` (lower_snake_case)")

    @classmethod
    def possible_failures(cls, params: Mapping[str, Any] | None = None) -> frozenset[str]:
        code = (params or {}).get("code", GENERIC)
        return frozenset({GENERIC, code})

    def update(self) -> Status:
        return self.fail(self.reason, code=self.code)
