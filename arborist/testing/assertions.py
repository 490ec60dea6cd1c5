"""The harness's assertions: each says what was expected and what happened, then the run's state.

`MissionAssertions` is mixed into `MissionHarness`; it reads the harness's recorder (node
visits), robot (commands sent), report and outcome.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from arborist.testing.patterns import as_status, first_missing, matches, pattern_text

if TYPE_CHECKING:
    from arborist.mission import RunReport
    from arborist.testing.recording import VisitRecorder

__all__ = ["MissionAssertionError", "MissionAssertions"]


class MissionAssertionError(AssertionError):
    """A harness assertion failed; the message says what was expected, what happened, and ends
    with the run's state (outcome, the last node statuses, the last report entries)."""


class MissionAssertions:
    """assert_* methods and the failure-message context, for MissionHarness (which provides
    the state below and statuses(), commands(), object_record())."""

    outcome: str
    reason: str
    recorder: VisitRecorder
    report: RunReport
    start_s: float

    def assert_outcome(self, expected: str = "success", *, reason_contains: str = "") -> None:
        """The run ended with `expected` (and a reason containing `reason_contains`)."""
        if self.outcome != expected or reason_contains not in self.reason:
            want = f"outcome '{expected}'"
            if reason_contains:
                want += f" with a reason containing {reason_contains!r}"
            got = f"'{self.outcome}'" + (f" ({self.reason})" if self.reason else "")
            self._fail(f"expected {want}, got {got}")

    def assert_statuses(
        self, node: str, expected: Sequence[Any], *, collapse_repeats: bool = True
    ) -> None:
        """`node`'s statuses match `expected`, a list of statuses (or names) where `...` matches
        any run; with collapse_repeats (default) consecutive repeats are compared once."""
        pattern = [e if e is Ellipsis else as_status(e) for e in expected]
        actual = self.statuses(node, collapse_repeats=collapse_repeats)
        if not matches(actual, pattern):
            self._fail(
                f"expected the statuses of '{node}' to match {pattern_text(pattern)}, "
                f"got {pattern_text(actual)}"
            )

    def assert_visited(self, nodes: Sequence[str]) -> None:
        """The nodes (names or types) started in this order (others may run in between)."""
        for node in nodes:
            self.recorder.check_node(node)
        entries = self.recorder.entries()
        missing = first_missing(entries, list(nodes), lambda v, want: want in (v.name, v.type))
        if missing is not None:
            order = " -> ".join(nodes)
            after = f" after '{nodes[missing - 1]}'" if missing else ""
            self._fail(
                f"expected the nodes to run in the order {order}; "
                f"'{nodes[missing]}' never started{after}"
            )

    def assert_not_visited(self, node: str) -> None:
        """`node` (a name or type) was never ticked."""
        seen = self.recorder.of(node)
        if seen:
            self._fail(f"expected '{node}' never to run; it ran first at {seen[0]}")

    def assert_sent(self, command: str, *, count: int | None = None) -> list[Any]:
        """The arm received `command` (exactly `count` times if given); returns those commands."""
        sent = self.commands(command)
        if (count is None and not sent) or (count is not None and len(sent) != count):
            want = f"exactly {count}" if count is not None else "at least one"
            self._fail(
                f"expected {want} '{command}' command(s), got {len(sent)}; "
                f"commands sent: {_command_summary(self.commands())}"
            )
        return sent

    def assert_not_sent(self, command: str, *, after_s: float | None = None) -> None:
        """The arm never received `command` (or not after robot time after_s since the start)."""
        since = -float("inf") if after_s is None else self.start_s + after_s
        sent = [c for c in self.commands(command) if c.time_s > since]
        if sent:
            when = f" after t={after_s:g} s" if after_s is not None else ""
            first = sent[0]
            self._fail(
                f"expected no '{command}' command{when}; got {len(sent)}, the first at "
                f"t={first.time_s - self.start_s:.3f} s with {first.args}"
            )

    def assert_object(
        self, object_id: str, *, failed: str | None = None, **stages: dict[str, Any]
    ) -> dict[str, Any]:
        """The report's record of `object_id` holds these stage fields (e.g. decided={"bin": "b1"})
        and, with `failed`, a failure whose reason contains that text. Returns the record."""
        try:
            record = self.object_record(object_id)
        except KeyError as error:
            self._fail(str(error.args[0]))
        problems = []
        for stage, fields in stages.items():
            got = record.get(stage)
            if got is None:
                problems.append(f"no '{stage}' stage")
                continue
            for key, value in fields.items():
                if key not in got:
                    problems.append(f"{stage}.{key} missing (expected {value!r})")
                elif got[key] != value:
                    problems.append(f"{stage}.{key} is {got[key]!r}, expected {value!r}")
        if failed is not None and not any(failed in f["reason"] for f in record["failures"]):
            reasons = [f["reason"] for f in record["failures"]] or "none"
            problems.append(f"no failure mentioning {failed!r} (failures: {reasons})")
        if problems:
            self._fail(f"object '{object_id}': {'; '.join(problems)}; record: {record}")
        return record

    # ------------------------------------------------------------------ messages
    def describe(self, last: int = 8) -> str:
        """The run's state for failure messages: outcome, the last node statuses and report log."""
        state = self.outcome + (f": {self.reason}" if self.reason else "")
        lines = [
            f"mission '{self.mission.name}' ({self.mission.path}) on {self.device}, "
            f"seed {self.seed}: {state} at tick {self.ticks}, t={self.time_s:.3f} s"
        ]
        visits = self.recorder.visits[-last:]
        lines.append(f"last {len(visits)} node statuses:" if visits else "no node was ticked")
        lines += [f"  {v}" for v in visits]
        log = self.report.log[-last:]
        if log:
            lines.append(f"last {len(log)} report log entries:")
            lines += [f"  t={e.get('t_s', 0):.3f}s {e.get('message', '')}" for e in log]
        if self.report.errors:
            lines.append("report errors: " + "; ".join(self.report.errors))
        trace = self.report.extra.get("traceback")
        if trace:
            lines.append("error traceback (end):")
            lines += [f"  {line}" for line in trace.rstrip().splitlines()[-6:]]
        return "\n".join(lines)

    def _fail(self, message: str) -> None:
        raise MissionAssertionError(f"{message}\n{self.describe()}")


def _command_summary(commands: list[Any], last: int = 8) -> str:
    if not commands:
        return "none"
    names = [c.name for c in commands]
    counts: dict[str, int] = {}
    for name in names:
        counts[name] = counts.get(name, 0) + 1
    tail = ", ".join(names[-last:])
    return ", ".join(f"{n} x{k}" for n, k in counts.items()) + f" (last: {tail})"
