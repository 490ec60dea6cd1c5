"""Nodes that wait in robot time: `wait` (a leaf) and `timeout` (a decorator).

Both read the robot's clock through the context (`context.now()`), so on the simulator they
advance with simulated time and on the real board with the wall clock.
"""

from __future__ import annotations

from arborist.behaviours.failures import TIMEOUT
from arborist.behaviours.node import DecoratorNode, Node
from arborist.behaviours.params import Param
from py_trees.common import Status


class Wait(Node):
    """Succeed once `seconds` of robot time have passed since the node started."""

    type_name = "wait"
    seconds = Param(float, unit="s", minimum=0.0, doc="how long to wait, robot time")

    def initialise(self) -> None:
        self.until_s = self.context.now() + self.seconds

    def update(self) -> Status:
        remaining_s = self.until_s - self.context.now()
        if remaining_s <= 0.0:
            self.feedback_message = f"waited {self.seconds:g} s"
            return Status.SUCCESS
        self.feedback_message = f"{remaining_s:.2f} s left"
        return Status.RUNNING


class Timeout(DecoratorNode):
    """Fail (and halt the child) if the child is still running after `seconds` of robot time.

    The failure's code is `timeout`; a halted child stops what it commands (the arm holds).
    """

    type_name = "timeout"
    failure_codes = (TIMEOUT,)
    seconds = Param(float, unit="s", minimum=0.0, doc="time allowed to the child, robot time")

    def initialise(self) -> None:
        self.deadline_s = self.context.now() + self.seconds
        self.feedback_message = ""

    def update(self) -> Status:
        status = self.decorated.status
        if status == Status.RUNNING and self.context.now() >= self.deadline_s:
            self.decorated.stop(Status.INVALID)
            return self.fail(f"timed out after {self.seconds:g} s", code=TIMEOUT)
        return status
