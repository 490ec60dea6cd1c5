"""`sortable`: does a sorting rule take the target's colour? (before picking it up)."""

from __future__ import annotations

from arborist.behaviours import Input, Status
from arborist.plugins.skill_support import Skill


class Sortable(Skill):
    """Succeed when some sorting rule sorts the target's colour; else record "unknown colour"."""

    type_name = "sortable"
    failure_codes = ("unknown_colour",)
    target = Input(dict, doc="the object to check")

    def update(self) -> Status:
        problem = self.missing("sorting")
        if problem:
            return self.fail(problem, code="config")
        rules = self.context.resource("sorting")
        colour = self.target.get("colour")
        if not rules.knows(colour):
            return self.fail(
                f"unknown colour '{colour}': the sorting rules sort {', '.join(rules.colours)}",
                self.target,
                code="unknown_colour",
            )
        self.feedback_message = f"{colour} is sorted"
        return Status.SUCCESS
