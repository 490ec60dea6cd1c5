"""The `recover:` decorator in missions: its syntax, and the load-time check of its codes.

    recover:
      attempts: 3                       # optional: tries of the child in all
      on:
        grasp_missed: retry(2)          # up to 2 more tries for this code
        unreachable: skip               # the recover succeeds: move on
        not_found: fail                 # the recover fails (as for any code not listed)
        dropped: {subtree: relocate}    # run a node; its outcome is the recover's
      child: {subtree: pick}

Each code must be one the child can fail with: the codes its nodes declare (following
subtrees), `resource_busy` for nodes that command a resource, `timeout` below a `timeout`, and
the generic `failed`. `possible_failures` computes that set.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Mapping
from typing import Any

from arborist.behaviours.failures import CODE_PATTERN, CONDITION, GENERIC
from arborist.behaviours.recover import FAIL, RETRY, RUN, SKIP, Action
from arborist.mission.errors import ErrorCollector, suggest
from arborist.mission.types import NodeSpec
from arborist.yamlsource import Locations, Path_

RETRY_FORM = re.compile(r"^retry(?:\((\d+)\))?$")
KEYS = ("name", "attempts", "on", "child")


def parse_action(value: Any) -> Action | str | None:
    """A text action as an Action, a problem text, or None when `value` should be a node."""
    if not isinstance(value, str):
        return None
    text = value.strip()
    if text in (SKIP, FAIL):
        return Action(text)
    match = RETRY_FORM.match(text.replace(" ", ""))
    if match:
        times = int(match.group(1)) if match.group(1) else 1
        if times < 1:
            return f"'{value}': retry needs at least one more try, e.g. retry(2)"
        return Action(RETRY, times=times)
    if text.startswith("retry"):
        return f"'{value}': write retry(N), N the number of further tries"
    return (
        f"unknown action '{value}'{suggest(text, ('retry', 'skip', 'fail'))}; expected "
        "retry(N), skip, fail or a node ({subtree: name}, {log: ...}, ...)"
    )


def parse_recover(
    body: Any,
    path: Path_,
    locations: Locations,
    registry: Any,
    errors: ErrorCollector,
    subtree_names: Collection[str],
) -> NodeSpec | None:
    """Parse `recover: {...}` at `path` (the node's path; the body is under "recover")."""
    from arborist.mission.parse import parse_node

    mark = locations.of(path)
    body_path = (*path, "recover")
    node_type = registry.get("recover")
    if not isinstance(body, dict):
        errors.add(locations.of(body_path), "recover: expected a mapping with 'on' and 'child'")
        return None
    spec = NodeSpec(type="recover", name="recover", mark=mark, path=path, node_type=node_type)
    on_key = "on"
    if "on" not in body and "True" in body:  # YAML 1.1 reads a bare `on` key as true
        on_key = "True"
    for key in body:
        if key not in KEYS and key != on_key:
            errors.add(
                locations.of((*body_path, key)),
                f"recover: unknown parameter '{key}'{suggest(str(key), KEYS)}; "
                f"it takes: {', '.join(KEYS)}",
            )
    name = body.get("name", "recover")
    if not isinstance(name, str) or not name.strip():
        errors.add(locations.of((*body_path, "name")), "recover: name must be non-empty text")
    else:
        spec.name = name
    attempts = body.get("attempts", 0)
    if isinstance(attempts, bool) or not isinstance(attempts, int) or attempts < 0:
        errors.add(
            locations.of((*body_path, "attempts")),
            f"recover: attempts must be a whole number >= 1 (or 0: no limit), got {attempts!r}",
        )
        attempts = 0
    if "child" not in body:
        errors.add(mark, "recover: needs a 'child' (the node whose failures it handles)")
    else:
        child = parse_node(
            body["child"], (*body_path, "child"), locations, registry, errors, subtree_names
        )
        if child is not None:
            spec.children.append(child)
    actions = _parse_on(
        body.get(on_key), body_path, on_key, locations, registry, errors, subtree_names, spec
    )
    spec.params = {"attempts": attempts, "on": actions}
    spec.keys = {}
    spec.on_path = (*body_path, on_key)
    return spec


def _parse_on(value, body_path, on_key, locations, registry, errors, subtree_names, spec) -> dict:
    from arborist.mission.parse import parse_node

    on_path = (*body_path, on_key)
    if not isinstance(value, dict) or not value:
        errors.add(
            locations.of(on_path if value is not None else body_path),
            "recover: 'on' must map reason codes to actions, e.g. "
            "{grasp_missed: retry(2), unreachable: skip}",
        )
        return {}
    actions: dict[str, Action] = {}
    handlers = 0
    for code, action in value.items():
        where = locations.of((*on_path, code))
        if not isinstance(code, str) or not CODE_PATTERN.match(code):
            errors.add(where, f"recover: {code!r} is not a reason code like 'grasp_missed'")
            continue
        parsed = parse_action(action)
        if isinstance(parsed, Action):
            actions[code] = parsed
        elif isinstance(parsed, str):
            errors.add(where, f"recover: on {code}: {parsed}")
        else:
            handler = parse_node(
                action, (*on_path, code), locations, registry, errors, subtree_names
            )
            if handler is not None:
                spec.children.append(handler)
                actions[code] = Action(RUN, handler=handlers)
                handlers += 1
    return actions


def possible_failures(
    spec: NodeSpec, subtrees: Mapping[str, NodeSpec], via: tuple[str, ...] = ()
) -> frozenset[str]:
    """Every reason code `spec` (and what it runs) can fail with."""
    if spec.subtree is not None:
        body = subtrees.get(spec.subtree)
        if body is None or spec.subtree in via:
            return frozenset({GENERIC, *condition_failures(spec)})
        inner = possible_failures(body, subtrees, (*via, spec.subtree))
        return inner | condition_failures(spec)
    node_type = spec.node_type
    if node_type is None:
        return frozenset({GENERIC})
    codes = {GENERIC, *node_type.failures(spec.params), *condition_failures(spec)}
    if spec.type == "recover" and spec.children:
        actions: dict[str, Action] = spec.params.get("on", {})
        skipped = {code for code, action in actions.items() if action.kind == SKIP}
        codes |= possible_failures(spec.children[0], subtrees, via) - skipped
        for handler in spec.children[1:]:
            codes |= possible_failures(handler, subtrees, via)
        return frozenset(codes)
    for child in spec.children:
        codes |= possible_failures(child, subtrees, via)
    return frozenset(codes)


def condition_failures(spec: NodeSpec) -> set[str]:
    """Codes a node's own conditions add (`failure_if`, `while`)."""
    checks = spec.conditions.checks if spec.conditions else {}
    return {CONDITION} if {"failure_if", "while"} & set(checks) else set()


def check_recovery(
    roots: list[NodeSpec],
    subtrees: Mapping[str, NodeSpec],
    locations: Mapping[str, Locations],
    errors: ErrorCollector,
) -> None:
    """Every code a `recover:` routes must be one its child can fail with."""
    for root in roots:
        for spec in root.walk():
            if spec.type != "recover" or not spec.children:
                continue
            can = possible_failures(spec.children[0], subtrees)
            where = locations.get(spec.mark.file)
            for code in spec.params.get("on", {}):
                if code in can:
                    continue
                on_path = spec.on_path or (*spec.path, "recover", "on")
                mark = where.of((*on_path, code)) if where else spec.mark
                errors.add(
                    mark,
                    f"recover '{spec.name}': its child cannot fail with '{code}'"
                    f"{suggest(code, can)}; it can fail with: {', '.join(sorted(can))}",
                )
