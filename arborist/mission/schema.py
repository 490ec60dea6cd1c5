"""A JSON Schema for mission files, built from the registry so that new plugins show up."""

from __future__ import annotations

from typing import Any

from arborist.behaviours.failures import CODE_PATTERN
from arborist.behaviours.params import KEY_PATTERN
from arborist.mission.conditions import POST_KEYS, PRE_KEYS
from arborist.mission.load import DEFAULT_RATE_HZ, DEFAULT_TIMEOUT_S, DEVICES, MAX_RATE_HZ
from arborist.mission.registry import Registry
from arborist.mission.types import NodeType

SCHEMA_URI = "https://json-schema.org/draft/2020-12/schema"
NODE_REF = {"$ref": "#/$defs/node"}
EXPRESSION = {
    "type": ["string", "number", "boolean"],
    "description": "a blackboard expression (see the mission reference, Conditions)",
}
ASSIGNMENTS = {
    "type": "object",
    "propertyNames": {"pattern": KEY_PATTERN.pattern},
    "additionalProperties": {"type": ["string", "number", "boolean", "null"]},
    "description": "blackboard key: expression, written after the node",
}


def _conditions(taken: set[str]) -> dict[str, Any]:
    """The condition and post-action keys every node body may have (unless its own)."""
    found = {key: dict(EXPRESSION) for key in PRE_KEYS if key not in taken}
    found.update({key: dict(ASSIGNMENTS) for key in POST_KEYS if key not in taken})
    return found


def _recover_on() -> dict[str, Any]:
    action = {"type": "string", "pattern": r"^\s*(retry(\(\s*[0-9]+\s*\))?|skip|fail)\s*$"}
    return {
        "type": "object",
        "minProperties": 1,
        "propertyNames": {"pattern": CODE_PATTERN.pattern},
        "additionalProperties": {"anyOf": [action, NODE_REF]},
        "description": "reason code -> retry(N) | skip | fail | a node",
    }


def _subtree_call() -> dict[str, Any]:
    long_form = {
        "type": "object",
        "properties": {
            "name": {"type": "string", "description": "the subtree to call"},
            "ports": {
                "type": "object",
                "propertyNames": {"pattern": KEY_PATTERN.pattern},
                "additionalProperties": {"type": "string", "pattern": KEY_PATTERN.pattern},
                "description": "the subtree's key: the caller's key",
            },
            "auto_remap": {"type": "boolean", "default": False},
            **_conditions(set()),
        },
        "required": ["name"],
        "additionalProperties": False,
        "description": "a call with its own blackboard scope",
    }
    return {
        "type": "object",
        "properties": {"subtree": {"anyOf": [{"type": "string"}, long_form]}},
        "required": ["subtree"],
        "additionalProperties": False,
    }


def _node_schema(node_type: NodeType) -> dict[str, Any]:
    properties: dict[str, Any] = {"name": {"type": "string", "description": "display name"}}
    for name, param in node_type.params.items():
        properties[name] = param.json_schema()
    for name, port in node_type.ports.items():
        properties[name] = {
            "type": "string",
            "pattern": KEY_PATTERN.pattern,
            "description": f"blackboard key ({port.direction}) {port.doc}".strip(),
        }
        if port.default_key:
            properties[name]["default"] = port.default_key
    if node_type.name == "recover":
        properties["on"] = _recover_on()
    properties.update(_conditions(set(properties)))
    required = [n for n, p in node_type.params.items() if p.required]
    required += [n for n, p in node_type.ports.items() if not p.default_key]
    if node_type.kind == "composite":
        properties["children"] = {"type": "array", "items": NODE_REF, "minItems": 1}
        required.append("children")
    elif node_type.kind == "decorator":
        properties["child"] = NODE_REF
        required.append("child")
    body: dict[str, Any] = {
        "type": "object",
        "properties": properties,
        "additionalProperties": False,
        "description": node_type.doc,
    }
    if required:
        body["required"] = sorted(set(required))
    else:
        body = {"anyOf": [body, {"type": "null"}], "description": node_type.doc}
    if node_type.kind == "composite":
        body = {"anyOf": [body, {"type": "array", "items": NODE_REF, "minItems": 1}]}
    return {
        "type": "object",
        "properties": {node_type.name: body},
        "required": [node_type.name],
        "additionalProperties": False,
    }


def mission_schema(registry: Registry) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a mission file for this registry."""
    types = registry.node_types()
    bare = [
        t.name
        for t in types
        if t.kind == "leaf"
        and not any(p.required for p in t.params.values())
        and all(p.default_key for p in t.ports.values())
    ]
    node = {
        "anyOf": [
            {"type": "string", "enum": bare, "description": "a node type without parameters"},
            _subtree_call(),
            *[_node_schema(t) for t in types],
        ]
    }
    path = {"type": "string", "description": "a file path, relative to the mission file"}
    paths = {"anyOf": [path, {"type": "array", "items": path}]}
    properties: dict[str, Any] = {
        "name": {"type": "string"},
        "description": {"type": "string"},
        "robot": {"type": "string", "description": "built-in robot name or description file"},
        "device": {"enum": list(DEVICES), "default": "sim"},
        "world": path,
        "camera": path,
        "rate_hz": {
            "type": "number",
            "exclusiveMinimum": 0,
            "maximum": MAX_RATE_HZ,
            "default": DEFAULT_RATE_HZ,
            "description": "tick rate, Hz, in robot time",
        },
        "timeout_s": {
            "type": "number",
            "exclusiveMinimum": 0,
            "default": DEFAULT_TIMEOUT_S,
            "description": "robot time after which the run stops as 'timeout', s",
        },
        "plugins": paths,
        "include": paths,
        "subtrees": {
            "type": "object",
            "propertyNames": {"pattern": KEY_PATTERN.pattern},
            "additionalProperties": NODE_REF,
        },
        "blackboard": {"type": "object", "propertyNames": {"pattern": KEY_PATTERN.pattern}},
        "tree": NODE_REF,
    }
    required = []
    for name, section in registry.sections().items():
        properties[name] = {**section.schema, "description": section.doc}
        if section.required:
            required.append(name)
    return {
        "$schema": SCHEMA_URI,
        "title": "arborist mission",
        "type": "object",
        "properties": properties,
        "additionalProperties": False,
        "required": ["tree", *required],
        "$defs": {"node": node},
    }
