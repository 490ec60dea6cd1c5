"""An example folder plugin: a node that counts how often it ran, on the blackboard."""

from arborist.behaviours import Node, Output, Param, Status


class Count(Node):
    """Add `step` to the blackboard counter `output` (starting from 0) and succeed."""

    type_name = "count"
    step = Param(int, 1, minimum=1, doc="how much to add")
    output = Output(int, key="count", doc="the counter")

    def update(self) -> Status:
        self.output = (self.output if self.has("output") else 0) + self.step
        return Status.SUCCESS
