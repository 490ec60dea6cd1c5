"""`succeed` and `fail`: fixed outcomes, to stub a branch or end a selector with a reason."""

from __future__ import annotations

from arborist.behaviours.node import Node
from arborist.behaviours.params import Param
from py_trees.common import Status


class Succeed(Node):
    """Succeed at once."""

    type_name = "succeed"

    def update(self) -> Status:
        return Status.SUCCESS


class Fail(Node):
    """Fail at once; `reason` becomes the failure reason in the run report."""

    type_name = "fail"
    reason = Param(str, "failed on purpose", doc="why, for the run report")

    def update(self) -> Status:
        self.feedback_message = self.reason
        return Status.FAILURE
