"""`log`: write a message to the run log (with robot time), then succeed."""

from __future__ import annotations

import logging

from arborist.behaviours.node import Node
from arborist.behaviours.params import Param
from py_trees.common import Status

LOGGER = logging.getLogger("arborist.mission")


class Log(Node):
    """Record `message` in the run report's log (with robot time) and the Python log."""

    type_name = "log"
    message = Param(str, doc="the text to record")
    level = Param(str, "info", choices=("debug", "info", "warning", "error"), doc="log level")

    def update(self) -> Status:
        self.context.log(self.message, level=self.level, node=self.name)
        LOGGER.log(logging.getLevelNamesMapping()[self.level.upper()], self.message)
        self.feedback_message = self.message
        return Status.SUCCESS
