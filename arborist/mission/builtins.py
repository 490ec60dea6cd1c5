"""The py_trees composites and decorators, by the names missions use.

sequence, selector, parallel; retry, repeat, inverter, pass_through, one_shot, condition,
eternal_guard, status_to_blackboard and the status converters (failure_is_success, ...).
The robot-time `timeout` and `for_each` are nodes in arborist.behaviours.
"""

from __future__ import annotations

from typing import Any

import py_trees
from py_trees import composites, decorators
from py_trees.common import OneShotPolicy, ParallelPolicy, Status

from arborist.behaviours.blackboard import OPERATORS, compare
from arborist.behaviours.failures import GENERIC
from arborist.behaviours.params import Input, Output, Param
from arborist.behaviours.recover import Recover
from arborist.mission.errors import Scope
from arborist.mission.types import Kind, NodeSpec, NodeType

PLUGIN = "arborist (built-in)"
_STATUSES = {"success": Status.SUCCESS, "failure": Status.FAILURE, "running": Status.RUNNING}


def _params(*params: Param) -> dict[str, Param]:
    return {p.name: p for p in params}


def _type(
    name: str,
    doc: str,
    kind: Kind,
    factory: Any,
    params: dict[str, Param] | None = None,
    inputs: dict[str, Input] | None = None,
    outputs: dict[str, Output] | None = None,
    check: Any = None,
    own_failures: frozenset[str] = frozenset({GENERIC}),
) -> NodeType:
    return NodeType(
        name=name,
        doc=doc,
        kind=kind,
        params=params or {},
        inputs=inputs or {},
        outputs=outputs or {},
        factory=factory,
        plugin=PLUGIN,
        source=f"py_trees / {__name__}",
        check=check,
        own_failures=own_failures,
    )


def _parallel(name, params, keys, children, context):
    policy_name = params["policy"]
    if policy_name == "success_on_all":
        policy = ParallelPolicy.SuccessOnAll(synchronise=params["synchronise"])
    elif policy_name == "success_on_one":
        policy = ParallelPolicy.SuccessOnOne()
    else:
        chosen = [c for c in children if c.name in params["selected"]]
        policy = ParallelPolicy.SuccessOnSelected(chosen, synchronise=params["synchronise"])
    return composites.Parallel(name=name, policy=policy, children=children)


def _check_parallel(spec: NodeSpec, scope: Scope) -> None:
    selected = spec.params.get("selected") or []
    names = [c.name for c in spec.children]
    if spec.params.get("policy") == "success_on_selected":
        if not selected:
            scope.error("policy success_on_selected needs 'selected': names of children")
        for index, wanted in enumerate(selected):
            if wanted not in names:
                scope.error(
                    f"parallel '{spec.name}': no child named '{wanted}' "
                    f"(children: {', '.join(names) or 'none'})",
                    "selected",
                    index,
                )
    elif selected:
        scope.error("'selected' is only used with policy success_on_selected", "selected")


def _check_repeat(spec: NodeSpec, scope: Scope) -> None:
    if spec.params.get("times") == 0:
        scope.error("repeat: times must be -1 (forever) or at least 1, got 0", "times")


def _eternal_guard(name, params, keys, children, context):
    key, op, value = keys["key"], params["op"], params["value"]
    where = f"eternal_guard '{name}'"

    def condition(blackboard: py_trees.blackboard.Client) -> bool:
        return compare(blackboard.get(key), op, value, where)

    return decorators.EternalGuard(
        name=name, child=children[0], condition=condition, blackboard_keys=[key]
    )


def _recover(name, params, keys, children, context):
    return Recover(name, children[0], params["on"], children[1:], params["attempts"])


def _decorator(cls: type) -> Any:
    def factory(name, params, keys, children, context):
        return cls(name=name, child=children[0])

    return factory


_CONVERTERS = {
    "failure_is_success": decorators.FailureIsSuccess,
    "failure_is_running": decorators.FailureIsRunning,
    "success_is_failure": decorators.SuccessIsFailure,
    "success_is_running": decorators.SuccessIsRunning,
    "running_is_failure": decorators.RunningIsFailure,
    "running_is_success": decorators.RunningIsSuccess,
    "inverter": decorators.Inverter,
    "pass_through": decorators.PassThrough,
}


def builtin_types() -> list[NodeType]:
    """Every built-in composite and decorator type."""
    memory_doc = "resume at the running child on the next tick instead of starting over"
    found = [
        _type(
            "sequence",
            "Run children in order; fail as soon as one fails, succeed when all succeed.",
            "composite",
            lambda name, params, keys, children, context: composites.Sequence(
                name=name, memory=params["memory"], children=children
            ),
            _params(Param(bool, True, doc=memory_doc, name="memory")),
        ),
        _type(
            "selector",
            "Try children in order until one succeeds (a fallback); fail if all fail.",
            "composite",
            lambda name, params, keys, children, context: composites.Selector(
                name=name, memory=params["memory"], children=children
            ),
            _params(Param(bool, False, doc=memory_doc, name="memory")),
        ),
        _type(
            "parallel",
            "Tick all children every tick; the policy decides when the parallel succeeds.",
            "composite",
            _parallel,
            _params(
                Param(
                    str,
                    "success_on_all",
                    choices=("success_on_all", "success_on_one", "success_on_selected"),
                    doc="when to succeed",
                    name="policy",
                ),
                Param(bool, True, doc="finished children are not ticked again", name="synchronise"),
                Param(list[str], [], doc="child names for success_on_selected", name="selected"),
            ),
            check=_check_parallel,
        ),
        _type(
            "retry",
            "Run the child again after a failure, up to `attempts` tries in all.",
            "decorator",
            lambda name, params, keys, children, context: decorators.Retry(
                name=name, child=children[0], num_failures=params["attempts"]
            ),
            _params(Param(int, 3, minimum=1, doc="tries before failing", name="attempts")),
        ),
        _type(
            "recover",
            "Run the child; on failure act on its reason code: retry(N), skip, fail or a node.",
            "decorator",
            _recover,
            _params(
                Param(
                    int, 0, minimum=0, doc="tries of the child in all; 0: no limit", name="attempts"
                ),
                Param(dict, {}, doc="reason code -> retry(N) | skip | fail | a node", name="on"),
            ),
        ),
        _type(
            "repeat",
            "Run the child again after each success, `times` successes in all (-1: forever).",
            "decorator",
            lambda name, params, keys, children, context: decorators.Repeat(
                name=name, child=children[0], num_success=params["times"]
            ),
            _params(Param(int, -1, minimum=-1, doc="successes needed; -1 forever", name="times")),
            check=_check_repeat,
        ),
        _type(
            "one_shot",
            "Run the child to completion once; afterwards return its final status.",
            "decorator",
            lambda name, params, keys, children, context: decorators.OneShot(
                name=name,
                child=children[0],
                policy=OneShotPolicy[params["policy"].upper()],
            ),
            _params(
                Param(
                    str,
                    "on_successful_completion",
                    choices=("on_successful_completion", "on_completion"),
                    doc="on_completion also latches a failure",
                    name="policy",
                )
            ),
        ),
        _type(
            "condition",
            "Tick the child until it returns `status`, then succeed (running until then).",
            "decorator",
            lambda name, params, keys, children, context: decorators.Condition(
                name=name, child=children[0], status=_STATUSES[params["status"]]
            ),
            _params(
                Param(
                    str,
                    "success",
                    choices=tuple(_STATUSES),
                    doc="status to wait for",
                    name="status",
                )
            ),
        ),
        _type(
            "eternal_guard",
            "Before every tick, check blackboard `key` <op> `value`; fail the child if false.",
            "decorator",
            _eternal_guard,
            _params(
                Param(str, "==", choices=tuple(OPERATORS), doc="comparison", name="op"),
                Param(object, True, doc="value to compare with", name="value"),
            ),
            inputs={"key": _named(Input(object, required=True, doc="key guarded"), "key")},
        ),
        _type(
            "status_to_blackboard",
            "Run the child and write its status ('SUCCESS', ...) under blackboard `key`.",
            "decorator",
            lambda name, params, keys, children, context: decorators.StatusToBlackboard(
                name=name, child=children[0], variable_name=keys["key"]
            ),
            outputs={"key": _named(Output(object, required=True, doc="key written"), "key")},
        ),
    ]
    for name, cls in _CONVERTERS.items():
        if name == "inverter":
            doc = "Turn the child's success into failure and its failure into success."
        elif name == "pass_through":
            doc = "Report the child's status unchanged (a named grouping point)."
        else:
            before, after = name.split("_is_")
            doc = f"Report the child's {before} as {after}."
        found.append(_type(name, doc, "decorator", _decorator(cls)))
    return found


def _named(port: Any, name: str) -> Any:
    port.__set_name__(None, name)
    return port
