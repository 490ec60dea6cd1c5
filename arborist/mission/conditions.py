"""Conditions and post-actions on any node, over blackboard expressions (arborist.mission.
expressions):

    - approach:
        skip_if: "target.colour == 'red'"      # not run; succeeds
        failure_if: "attempts >= 3"            # not run; fails with code `condition`
        success_if: "target.placed"            # not run; succeeds
        while: "not stop_requested"            # checked before every tick: false before it
                                               # starts skips it, while it runs halts it and
                                               # fails it with code `condition`
        on_success: {approached: "approached + 1"}   # blackboard key: expression
        on_failure: {last_failure: "'approach'"}
        on_halted: {halted: "true"}

The pre-conditions are checked (in the order failure_if, success_if, skip_if, while) only when the
node is about to start; `while` also on every tick while it runs. Post-actions run once the node
has finished (or was halted). An expression that cannot be computed on the present blackboard
(a missing key or field) fails the node with code `condition` and says why.

Parsing and the load-time checks are here too (`take_conditions`, `check_conditions`); the run
time is `attach_conditions`, which wraps the built behaviour's tick and stop in place (no extra
node in the tree, so views and reports see the node itself).
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import msgspec
import py_trees
from py_trees.common import Access, Status

from arborist.behaviours.failures import CONDITION, next_stamp
from arborist.behaviours.params import KEY_PATTERN
from arborist.mission.errors import ErrorCollector, EvaluationError, ExpressionError
from arborist.yamlsource import Locations, Mark, Path_

if TYPE_CHECKING:
    from arborist.mission.expressions import Expression

# arborist.mission.expressions (its parser and a dozen node classes) is imported where an
# expression is met: a mission without conditions does not pay for it at start-up.

PRE_KEYS = ("failure_if", "success_if", "skip_if", "while")
POST_KEYS = ("on_success", "on_failure", "on_halted")
CONDITION_KEYS = (*PRE_KEYS, *POST_KEYS)


class Conditions(msgspec.Struct):
    """A node's parsed conditions (by key) and post-actions (key -> {blackboard key: expr})."""

    checks: dict[str, Expression] = msgspec.field(default_factory=dict)
    posts: dict[str, dict[str, Expression]] = msgspec.field(default_factory=dict)
    marks: dict[tuple[str, ...], Mark] = msgspec.field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(self.checks or self.posts)

    def reads(self) -> set[str]:
        """Blackboard keys the pre-conditions read."""
        return {key for expr in self.checks.values() for key in expr.keys}

    def post_reads(self) -> set[str]:
        """Blackboard keys the post-actions read."""
        return {k for assigns in self.posts.values() for e in assigns.values() for k in e.keys}

    def writes(self) -> set[str]:
        """Blackboard keys the post-actions write."""
        return {key for assigns in self.posts.values() for key in assigns}

    def renamed(self, rename: Callable[[str], str]) -> Conditions:
        """The same conditions with every blackboard key passed through `rename` (scopes)."""
        return Conditions(
            {k: e.renamed(rename) for k, e in self.checks.items()},
            {
                k: {rename(key): e.renamed(rename) for key, e in assigns.items()}
                for k, assigns in self.posts.items()
            },
            dict(self.marks),
        )


# ----------------------------------------------------------------------------- parsing
@lru_cache(maxsize=64)
def _line(path: str, line: int) -> str:
    try:
        with open(path, encoding="utf-8") as handle:
            for number, text in enumerate(handle, start=1):
                if number == line:
                    return text
    except OSError:
        pass
    return ""


def expression_mark(mark: Mark, offset: int) -> Mark:
    """The file:line:col of character `offset` of an expression written at `mark`."""
    text = _line(mark.file, mark.line)
    quoted = 0 < mark.column <= len(text) and text[mark.column - 1] in "'\""
    return Mark(mark.file, mark.line, mark.column + offset + int(quoted))


def _text(value: Any) -> Any:
    if value is True:
        return "true"
    if value is False:
        return "false"
    if value is None:
        return "null"
    return value


def take_conditions(
    body: dict[str, Any],
    body_path: Path_,
    locations: Locations,
    errors: ErrorCollector,
    own: Collection[str] = (),
) -> tuple[dict[str, Any], Conditions]:
    """Split a node's condition keys off its parameters; parse them (problems to `errors`).

    A parameter the node type declares itself (`own`, e.g. for_each's on_failure) stays one.
    """
    keys = [key for key in CONDITION_KEYS if key not in own]
    rest = {k: v for k, v in body.items() if k not in keys}
    conditions = Conditions()
    for key in keys:
        if key not in body:
            continue
        path = (*body_path, key)
        mark = locations.of(path)
        value = body[key]
        if key in PRE_KEYS:
            parsed = _parse_one(_text(value), mark, key, errors)
            if parsed is not None:
                conditions.checks[key] = parsed
                conditions.marks[(key,)] = mark
            continue
        if not isinstance(value, dict) or not value:
            errors.add(
                mark,
                f"{key}: expected a mapping of blackboard key: expression, e.g. "
                '{placed: "placed + 1"}',
            )
            continue
        assigns: dict[str, Expression] = {}
        for target, text in value.items():
            where = locations.of((*path, target))
            if not KEY_PATTERN.match(str(target)):
                errors.add(where, f"{key}: '{target}' is not a blackboard key name")
                continue
            parsed = _parse_one(_text(text), where, f"{key}: {target}", errors)
            if parsed is not None:
                assigns[str(target)] = parsed
                conditions.marks[(key, str(target))] = where
        conditions.posts[key] = assigns
    return rest, conditions


def _parse_one(text: Any, mark: Mark, what: str, errors: ErrorCollector) -> Expression | None:
    from arborist.mission.expressions import parse

    try:
        return parse(text)
    except ExpressionError as error:
        errors.add(expression_mark(mark, error.offset), f"{what}: {error.message}")
        return None


def check_conditions(
    conditions: Conditions, phase: str, types_of: Callable[[str], str], errors: ErrorCollector
) -> None:
    """Type-check the pre-conditions (phase "before") or the post-actions ("after") against
    the types of the keys they read (`types_of(name)`); a condition must be true or false."""
    if not conditions:
        return
    from arborist.mission.expressions import ANY, BOOL, infer

    if phase == "before":
        for key, expression in conditions.checks.items():
            mark = conditions.marks[(key,)]
            types = {name: types_of(name) for name in expression.keys}
            try:
                kind = infer(expression, types)
            except ExpressionError as error:
                errors.add(expression_mark(mark, error.offset), f"{key}: {error.message}")
                continue
            if kind not in (BOOL, ANY):
                article = "an" if kind[0] in "aeiou" else "a"
                errors.add(
                    mark, f"{key}: must be true or false, but '{expression}' is {article} {kind}"
                )
        return
    for key, assigns in conditions.posts.items():
        for target, expression in assigns.items():
            mark = conditions.marks[(key, target)]
            try:
                infer(expression, {name: types_of(name) for name in expression.keys})
            except ExpressionError as error:
                errors.add(expression_mark(mark, error.offset), f"{key}: {target}: {error.message}")


# ----------------------------------------------------------------------------- run time
class _Guard:
    """The conditions of one built behaviour, with its own blackboard client."""

    def __init__(self, node: py_trees.behaviour.Behaviour, conditions: Conditions, log: Any):
        self.node = node
        self.conditions = conditions
        self.log = log
        self.client = py_trees.blackboard.Client(name=f"{node.name} (conditions)")
        for key in conditions.reads() | conditions.post_reads():
            self.client.register_key(key=key, access=Access.READ)
        for key in conditions.writes():
            self.client.register_key(key=key, access=Access.WRITE)

    def lookup(self, key: str) -> Any:
        try:
            return self.client.get(key)
        except KeyError:
            raise EvaluationError(f"blackboard key '{key}' has no value yet") from None

    def holds(self, key: str) -> bool:
        expression = self.conditions.checks[key]
        value = expression.evaluate(self.lookup)
        if not isinstance(value, bool):
            raise EvaluationError(f"'{expression}' gave {value!r}, not true or false")
        return value

    def before_start(self) -> tuple[Status, str] | None:
        """(status, why) when a pre-condition decides the node without running it."""
        checks = self.conditions.checks
        for key, outcome in (
            ("failure_if", Status.FAILURE),
            ("success_if", Status.SUCCESS),
            ("skip_if", Status.SUCCESS),
        ):
            if key in checks and self.holds(key):
                verb = "skipped" if key == "skip_if" else key.replace("_if", "")
                return outcome, f"{verb}: {checks[key]}"
        if "while" in checks and not self.holds("while"):
            return Status.SUCCESS, f"skipped: while {checks['while']} is false"
        return None

    def run_posts(self, key: str) -> None:
        for target, expression in self.conditions.posts.get(key, {}).items():
            self.client.set(target, expression.evaluate(self.lookup))


def _fail(node: Any, why: str) -> None:
    node.feedback_message = why
    node.failure_code, node.failure_stamp = CONDITION, next_stamp()


def attach_conditions(node: py_trees.behaviour.Behaviour, conditions: Conditions, log: Any) -> None:
    """Wrap `node`'s tick and stop with its conditions and post-actions (in place).

    log(message, level) records what a halted node's post-action could not do.
    """
    guard = _Guard(node, conditions, log)
    tick, stop = node.tick, node.stop

    def decided(status: Status, why: str) -> Any:
        if status == Status.FAILURE:
            _fail(node, why)
        else:
            node.feedback_message = why
        node.status = status
        return node

    def posts(outcome: str) -> None:
        # Before the node is yielded: a parent may stop iterating this tick right after.
        try:
            guard.run_posts(outcome)
        except EvaluationError as error:
            node.status = Status.FAILURE
            _fail(node, f"{outcome}: {error}")

    def conditioned_tick():
        try:
            if node.status != Status.RUNNING:
                verdict = guard.before_start()
                if verdict is not None:
                    decided(*verdict)
                    posts("on_success" if verdict[0] == Status.SUCCESS else "on_failure")
                    yield node
                    return
            elif "while" in conditions.checks and not guard.holds("while"):
                conditioned_stop(Status.INVALID)  # a halt: the node stops what it commands
                yield decided(Status.FAILURE, f"stopped: while {conditions.checks['while']}")
                return
        except EvaluationError as error:
            if node.status == Status.RUNNING:
                conditioned_stop(Status.INVALID)
            yield decided(Status.FAILURE, f"condition: {error}")
            return
        for item in tick():
            if item is node and node.status in (Status.SUCCESS, Status.FAILURE):
                posts("on_success" if node.status == Status.SUCCESS else "on_failure")
            yield item

    def conditioned_stop(new_status: Status) -> None:
        was_running = node.status == Status.RUNNING
        stop(new_status)
        if new_status == Status.INVALID and was_running:
            try:
                guard.run_posts("on_halted")
            except EvaluationError as error:
                log(f"node '{node.name}': on_halted: {error}", "warning")

    node.tick = conditioned_tick
    node.stop = conditioned_stop
    node.arborist_conditions = conditions
