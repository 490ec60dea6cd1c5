"""Node syntax: a mission tree written by hand becomes `NodeSpec`s, every problem collected.

- home                                   # a type with no parameters
- detect: {colours: [yellow], output: objects}
- sequence: [a, b]                       # a composite's children, short form
- sequence: {name: Pick, memory: true, children: [...]}
- retry: {attempts: 3, child: grasp}
- subtree: pick_and_place                # a subtree defined under `subtrees:`
- subtree: {name: pick, ports: {target: obj}}   # its own blackboard scope, ports remapped
- approach: {skip_if: "target.colour == 'red'"}  # conditions on any node (conditions.py)
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

from arborist.behaviours.params import REQUIRED
from arborist.mission.conditions import take_conditions
from arborist.mission.errors import ErrorCollector, closest, suggest
from arborist.mission.registry import Registry
from arborist.mission.scopes import parse_subtree_call
from arborist.mission.types import NodeSpec
from arborist.yamlsource import Locations, Path_

STRUCTURE_KEYS = {
    "composite": ("name", "children"),
    "decorator": ("name", "child"),
    "leaf": ("name",),
}


def parse_node(
    value: Any,
    path: Path_,
    locations: Locations,
    registry: Registry,
    errors: ErrorCollector,
    subtree_names: Collection[str] = (),
) -> NodeSpec | None:
    """Parse one node (and its children); None if it is too broken to describe."""
    mark = locations.of(path)
    if isinstance(value, str):
        type_name, body, body_path = value, None, path
    elif isinstance(value, dict) and len(value) == 1:
        ((type_name, body),) = value.items()
        body_path = (*path, type_name)
    elif isinstance(value, dict):
        keys = ", ".join(str(k) for k in value) or "none"
        errors.add(
            mark,
            f"a node is one key, its type, with the parameters under it; got keys {keys} "
            "(indent the parameters under the node type?)",
        )
        return None
    else:
        errors.add(mark, f"a node is a type name or {{type: parameters}}, got {_kind(value)}")
        return None

    conditions = None
    if isinstance(body, dict):
        known = registry.get(type_name)
        own = set(known.params) | set(known.ports) if known is not None else set()
        body, conditions = take_conditions(body, body_path, locations, errors, own)
    spec = _parse_typed(
        type_name, body, body_path, path, mark, locations, registry, errors, subtree_names
    )
    if spec is not None and conditions:
        spec.conditions = conditions
    return spec


def _parse_typed(
    type_name: str,
    body: Any,
    body_path: Path_,
    path: Path_,
    mark: Any,
    locations: Locations,
    registry: Registry,
    errors: ErrorCollector,
    subtree_names: Collection[str],
) -> NodeSpec | None:
    if type_name == "subtree":
        return parse_subtree_call(body, body_path, path, mark, locations, errors)

    if type_name == "recover" and registry.get("recover") is not None:
        from arborist.mission.recover import parse_recover

        return parse_recover(body, path, locations, registry, errors, subtree_names)

    node_type = registry.get(type_name)
    if node_type is None:
        hint = registry.suggestion(type_name)
        if type_name in subtree_names:
            hint = f" ('{type_name}' is a subtree: write {{subtree: {type_name}}})"
        elif not hint:
            close = closest(type_name, subtree_names)
            hint = f" (did you mean {{subtree: {close}}}?)" if close else ""
        if registry.problems:
            hint += f" (note: {len(registry.problems)} plugin(s) failed to load, see warnings)"
        errors.add(mark, f"unknown node type '{type_name}'{hint}")
        return None

    if body is None:
        body = {}
    if isinstance(body, list) and node_type.kind == "composite":
        body = {"children": body}
        list_form = True
    else:
        list_form = False
    if not isinstance(body, dict):
        errors.add(
            locations.of(body_path),
            f"{type_name}: expected its parameters as a mapping, got {_kind(body)}",
        )
        return None

    spec = NodeSpec(type=type_name, name=type_name, mark=mark, path=path, node_type=node_type)
    allowed = [*STRUCTURE_KEYS[node_type.kind], *node_type.params, *node_type.ports]
    for key, item in body.items():
        item_path = body_path if list_form else (*body_path, key)
        where = locations.of(item_path)
        if key == "name":
            if isinstance(item, str) and item.strip():
                spec.name = item
            else:
                errors.add(where, f"{type_name}: name must be non-empty text, got {_kind(item)}")
        elif key == "children" and node_type.kind == "composite":
            if not isinstance(item, list) or not item:
                errors.add(where, f"{type_name}: children must be a list of at least one node")
                continue
            for index, child in enumerate(item):
                parsed = parse_node(
                    child, (*item_path, index), locations, registry, errors, subtree_names
                )
                if parsed is not None:
                    spec.children.append(parsed)
        elif key == "child" and node_type.kind == "decorator":
            parsed = parse_node(item, item_path, locations, registry, errors, subtree_names)
            if parsed is not None:
                spec.children.append(parsed)
        elif key in node_type.params:
            coerced, problem = node_type.params[key].check(item)
            if problem:
                errors.add(where, f"{type_name}: parameter '{key}': {problem}")
            else:
                spec.params[key] = coerced
        elif key in node_type.ports:
            problem = node_type.ports[key].check_key(item)
            if problem:
                errors.add(where, f"{type_name}: parameter '{key}': {problem}")
            else:
                spec.keys[key] = item
        else:
            errors.add(
                locations.of((*body_path, key)),
                f"{type_name}: unknown parameter '{key}'{suggest(str(key), allowed)}"
                f"; it takes: {', '.join(allowed)}",
            )

    for name, param in node_type.params.items():
        if name not in spec.params and name not in body:
            if param.required:
                errors.add(mark, f"{type_name}: missing parameter '{name}' ({param.describe()})")
            else:
                spec.params[name] = param.default
    for name, port in node_type.ports.items():
        if name not in spec.keys and name not in body:
            if port.default_key is None or port.default_key is REQUIRED:
                errors.add(mark, f"{type_name}: missing parameter '{name}' (a blackboard key)")
            else:
                spec.keys[name] = port.default_key
    if node_type.kind == "decorator" and "child" not in body:
        errors.add(mark, f"{type_name}: a decorator needs exactly one 'child'")
    if node_type.kind == "composite" and "children" not in body:
        errors.add(mark, f"{type_name}: needs 'children' (a list of nodes)")
    return spec


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return f"{type(value).__name__} {value!r}"[:60]
