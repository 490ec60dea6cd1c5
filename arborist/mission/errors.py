"""Mission errors: every problem is a `file:line:col: message`, and all are reported at once."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import msgspec

from arborist.yamlsource import Locations, Mark, Path_


class Issue(msgspec.Struct, frozen=True, order=True):
    """One validation error at a position in a mission file."""

    file: str
    line: int
    column: int
    message: str

    @classmethod
    def at(cls, mark: Mark, message: str) -> Issue:
        return cls(mark.file, mark.line, mark.column, message)

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}: {self.message}"


class ExpressionError(ValueError):
    """A bad expression: `offset` is the 0-based character where the problem starts."""

    def __init__(self, message: str, offset: int = 0):
        super().__init__(message)
        self.message = message
        self.offset = offset


class EvaluationError(ValueError):
    """An expression that cannot be computed on the present blackboard (names the problem)."""


class InvalidMissionError(ValueError):
    """A mission failed validation; `issues` lists every problem found."""

    def __init__(self, issues: Iterable[Issue]):
        self.issues = sorted(set(issues))
        super().__init__("\n".join(str(i) for i in self.issues) or "invalid mission")


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate nearest to a misspelt `name`, or None when nothing is close."""
    import difflib  # only ever on the way to an error message: not at start-up

    close = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return close[0] if close else None


def suggest(name: str, candidates: Iterable[str]) -> str:
    """' (did you mean 'grasp'?)' for a near miss, or '' when nothing is close."""
    close = closest(name, candidates)
    return f" (did you mean '{close}'?)" if close else ""


class ErrorCollector(msgspec.Struct):
    """Gathers issues from every validation step so that the user sees them all at once."""

    issues: list[Issue] = msgspec.field(default_factory=list)

    def add(self, mark: Mark, message: str) -> None:
        """Record one problem at a position."""
        self.issues.append(Issue.at(mark, message))

    def scope(self, locations: Locations, path: Path_, base_dir: Path) -> Scope:
        """A view for reporting problems inside one value of a file (e.g. a plugin section)."""
        return Scope(self, locations, tuple(path), base_dir)

    def __bool__(self) -> bool:
        return bool(self.issues)

    def raise_if_any(self) -> None:
        """Raise InvalidMissionError when anything was recorded."""
        if self.issues:
            raise InvalidMissionError(self.issues)


class Scope(msgspec.Struct, frozen=True):
    """Reports problems at positions relative to one value: `scope.error("bad", "colours", 0)`.

    `base_dir` is the folder of the file the value came from, for resolving relative paths.
    """

    collector: ErrorCollector
    locations: Locations
    path: Path_
    base_dir: Path

    def mark(self, *subpath: str | int) -> Mark:
        """The file:line:col of a value below this scope (or its nearest parent)."""
        return self.locations.of((*self.path, *subpath))

    def error(self, message: str, *subpath: str | int) -> None:
        """Record a problem at the value `subpath` below this scope."""
        self.collector.add(self.mark(*subpath), message)

    def child(self, *subpath: str | int) -> Scope:
        """The scope of a value below this one."""
        return Scope(self.collector, self.locations, (*self.path, *subpath), self.base_dir)
