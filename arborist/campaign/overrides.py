"""Parameter overrides: `--set node.param=v1,v2,...` (a sweep) and applying one setting.

`node` is a node's `name:` in the mission or its type (`grasp`): every node with that name or
type gets the value, checked against the node type's declared parameter (type, range, choices)
exactly as the mission loader checks a value written in the file. Values are YAML scalars
(`0.1`, `true`, `fast`); a list value is written in brackets (`[a, b]`).
"""

from __future__ import annotations

from typing import Any

import yaml

from arborist.campaign.errors import CampaignError
from arborist.mission.errors import suggest

__all__ = ["apply_overrides", "parse_set", "parse_value"]


def parse_value(text: str, option: str) -> Any:
    """One value of a --set option, read as a YAML scalar (or a [list])."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise CampaignError(f"{option}: cannot read the value {text!r}") from None
    if isinstance(value, dict) or value is None:
        message = f"{option}: expected a number, text, true/false or [list], got {text!r}"
        raise CampaignError(message)
    return value


def _split(text: str) -> list[str]:
    """Comma-separated values, keeping commas inside [brackets]."""
    parts, depth, current = [], 0, ""
    for char in text:
        depth += {"[": 1, "]": -1}.get(char, 0)
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    parts.append(current)
    return [p.strip() for p in parts]


def parse_set(text: str) -> tuple[str, list[Any]]:
    """'grasp.min_opening=0.05,0.1' -> ('grasp.min_opening', [0.05, 0.1])."""
    option = f"--set {text}"
    target, sep, values = text.partition("=")
    node, dot, param = target.strip().rpartition(".")
    if not sep or not dot or not node or not param:
        raise CampaignError(f"{option}: expected node.param=value[,value...]")
    items = _split(values)
    if any(not item for item in items):
        raise CampaignError(f"{option}: an empty value; expected node.param=v1,v2,...")
    parsed = [parse_value(item, option) for item in items]
    if len({repr(v) for v in parsed}) != len(parsed):
        raise CampaignError(f"{option}: a value is given twice")
    return f"{node}.{param}", parsed


def _specs(mission: Any) -> list[Any]:
    roots = [*mission.subtrees.values(), *([mission.tree] if mission.tree else [])]
    return [spec for root in roots for spec in root.walk() if spec.node_type is not None]


def apply_overrides(mission: Any, params: dict[str, Any], *, check_only: bool = False) -> None:
    """Set each 'node.param' value on every node of that name or type in a validated Mission
    (in place; with check_only, only check). CampaignError naming the node, parameter and
    value when one does not fit."""
    specs = _specs(mission)
    for target, value in params.items():
        node, _, param = target.rpartition(".")
        matched = [s for s in specs if node in (s.name, s.type)]
        if not matched:
            names = sorted({s.name for s in specs} | {s.type for s in specs})
            raise CampaignError(
                f"--set {target}: mission {mission.path} has no node named or typed "
                f"'{node}'{suggest(node, names)}"
            )
        for spec in matched:
            declared = spec.node_type.params
            if param not in declared:
                raise CampaignError(
                    f"--set {target}: node '{spec.name}' ({spec.type}) has no parameter "
                    f"'{param}'{suggest(param, list(declared))}; parameters: "
                    f"{', '.join(declared) or 'none'}"
                )
            coerced, problem = declared[param].check(value)
            if problem:
                raise CampaignError(f"--set {target}={value!r}: {problem} (node '{spec.name}')")
            if not check_only:
                spec.params[param] = coerced
