"""Declarations a node class makes: parameters and blackboard ports.

A node class lists its parameters as `Param` attributes and its blackboard keys as `Input` /
`Output` attributes. The mission loader checks YAML values against these declarations (type,
range, choices) and reports problems with file:line:col; inside the node the same attributes
read the validated value (`self.seconds`) or the blackboard (`self.target`, `self.output = ...`).
"""

from __future__ import annotations

import math
import re
import types
import typing
from collections.abc import Sequence
from typing import Any

from arborist.yamlsource import number_text_hint

KEY_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
SCOPED_KEY_PATTERN = re.compile(r"^/[A-Za-z_][A-Za-z0-9_]*-[0-9]+/[A-Za-z_][A-Za-z0-9_]*$")
"""A subtree call's own key as the builder names it: /<subtree>-<call number>/<key>."""


class _Required:
    """Marker for a parameter without a default: the mission must give it."""

    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()

_SCALARS: dict[type, str] = {bool: "bool", int: "int", float: "float", str: "str"}
_JSON_TYPES = {bool: "boolean", int: "integer", float: "number", str: "string"}


def type_label(kind: Any) -> str:
    """How a declared type reads in errors and listings: 'float', 'list[str]', 'any'."""
    if kind is Any or kind is object:
        return "any"
    origin = typing.get_origin(kind)
    if origin is list:
        (item,) = typing.get_args(kind) or (Any,)
        return f"list[{type_label(item)}]"
    if kind in _SCALARS:
        return _SCALARS[kind]
    return getattr(kind, "__name__", str(kind))


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def check_type(kind: Any, value: Any) -> tuple[Any, str | None]:
    """Coerce `value` to the declared type; return (value, None) or (value, what is wrong)."""
    if kind is Any or kind is object:
        return value, None
    origin = typing.get_origin(kind)
    if origin is list or kind is list:
        if not isinstance(value, list):
            return value, f"expected {type_label(kind)}, got {_describe(value)}"
        args = typing.get_args(kind)
        if not args:
            return list(value), None
        out = []
        for index, item in enumerate(value):
            coerced, problem = check_type(args[0], item)
            if problem:
                return value, f"item [{index}]: {problem}"
            out.append(coerced)
        return out, None
    if kind is dict or origin is dict:
        if not isinstance(value, dict):
            return value, f"expected a mapping, got {_describe(value)}"
        return dict(value), None
    if kind is float:
        if not _is_number(value):
            return value, f"expected a number, got {_describe(value)}{number_text_hint(value)}"
        try:
            number = float(value)
        except OverflowError:  # an integer too large for a float
            return value, f"must be finite, got an integer of {len(str(value))} digits"
        if not math.isfinite(number):
            return value, f"must be finite, got {value}"
        return number, None
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            return (
                value,
                f"expected a whole number, got {_describe(value)}{number_text_hint(value)}",
            )
        return value, None
    if kind is bool:
        if not isinstance(value, bool):
            return value, f"expected true or false, got {_describe(value)}"
        return value, None
    if kind is str:
        if not isinstance(value, str):
            return value, f"expected text, got {_describe(value)}"
        return value, None
    if isinstance(kind, type):
        if not isinstance(value, kind):
            return value, f"expected {type_label(kind)}, got {_describe(value)}"
        return value, None
    raise TypeError(f"unsupported parameter type {kind!r}")


def _describe(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    text = repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    return f"{type(value).__name__} {text}"


def json_schema_for(kind: Any) -> dict[str, Any]:
    """The JSON Schema fragment of a declared type."""
    if kind is Any or kind is object:
        return {}
    origin = typing.get_origin(kind)
    if origin is list or kind is list:
        args = typing.get_args(kind)
        return {"type": "array", "items": json_schema_for(args[0])} if args else {"type": "array"}
    if kind is dict or origin is dict:
        return {"type": "object"}
    if kind in _JSON_TYPES:
        return {"type": _JSON_TYPES[kind]}
    return {}


def _supported(kind: Any) -> bool:
    if kind is Any or kind is object or kind in _SCALARS or kind in (list, dict):
        return True
    origin = typing.get_origin(kind)
    if origin is list:
        args = typing.get_args(kind)
        return len(args) == 1 and _supported(args[0])
    if origin is dict:
        return True
    return isinstance(kind, type) and not isinstance(kind, types.GenericAlias)


class Param:
    """A node parameter: `seconds = Param(float, unit="s", minimum=0.0, doc="how long")`.

    Types: bool, int, float (ints accepted), str, list, list[X], dict, or any (`object`).
    `minimum` / `maximum` bound numbers (inclusive); `choices` limits the allowed values.
    On a node instance the attribute reads the validated value.
    """

    def __init__(
        self,
        kind: Any = object,
        default: Any = REQUIRED,
        *,
        unit: str | None = None,
        minimum: float | None = None,
        maximum: float | None = None,
        choices: Sequence[Any] | None = None,
        doc: str = "",
        name: str | None = None,
    ):
        if not _supported(kind):
            raise TypeError(f"unsupported parameter type {kind!r}")
        self.kind = kind
        self.default = default
        self.unit = unit
        self.minimum = minimum
        self.maximum = maximum
        self.choices = tuple(choices) if choices is not None else None
        self.doc = doc
        self.name = name or ""

    def __set_name__(self, owner: type, name: str) -> None:
        if not self.name:
            self.name = name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return obj.params[self.name]

    def __set__(self, obj: Any, value: Any) -> None:
        raise AttributeError(f"parameter '{self.name}' is read-only; set it in the mission")

    @property
    def required(self) -> bool:
        """True when the mission must give this parameter."""
        return self.default is REQUIRED

    def check(self, value: Any) -> tuple[Any, str | None]:
        """Validate one value: (coerced value, None) or (value, message saying what is wrong)."""
        value, problem = check_type(self.kind, value)
        if problem:
            return value, problem
        if self.choices is not None and value not in self.choices:
            allowed = ", ".join(repr(c) for c in self.choices)
            return value, f"must be one of {allowed}, got {value!r}"
        unit = f" {self.unit}" if self.unit else ""
        if self.minimum is not None and _is_number(value) and value < self.minimum:
            return value, f"must be >= {self.minimum}{unit}, got {value}{unit}"
        if self.maximum is not None and _is_number(value) and value > self.maximum:
            return value, f"must be <= {self.maximum}{unit}, got {value}{unit}"
        return value, None

    def describe(self) -> str:
        """One line for listings: 'seconds: float [s] >= 0 (default 1.0) how long'."""
        parts = [f"{self.name}: {type_label(self.kind)}"]
        if self.unit:
            parts.append(f"[{self.unit}]")
        if self.choices is not None:
            parts.append("one of " + "/".join(str(c) for c in self.choices))
        if self.minimum is not None:
            parts.append(f">= {self.minimum}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum}")
        parts.append("(required)" if self.required else f"(default {self.default!r})")
        if self.doc:
            parts.append(self.doc)
        return " ".join(parts)

    def json_schema(self) -> dict[str, Any]:
        """The JSON Schema of this parameter's value."""
        schema = json_schema_for(self.kind)
        if self.choices is not None:
            schema["enum"] = list(self.choices)
        if self.minimum is not None:
            schema["minimum"] = self.minimum
        if self.maximum is not None:
            schema["maximum"] = self.maximum
        description = self.doc + (f" [{self.unit}]" if self.unit else "")
        if description:
            schema["description"] = description
        if not self.required:
            schema["default"] = self.default
        return schema


class Port:
    """A blackboard key a node reads (`Input`) or writes (`Output`).

    The key defaults to `key` (or the attribute name); the mission renames it with a parameter of
    the port's name, e.g. `output: objects`. With `key=None` and `required=True` the mission
    must name the key (as `check: {key: holding}` does).
    """

    direction = "port"

    def __init__(
        self,
        kind: Any = object,
        *,
        key: str | None = None,
        param: str | None = None,
        required: bool = False,
        doc: str = "",
    ):
        if not _supported(kind):
            raise TypeError(f"unsupported port type {kind!r}")
        if key is not None and not KEY_PATTERN.match(key):
            raise ValueError(f"blackboard key {key!r} must be a name like 'objects' or 'target'")
        self.kind = kind
        self.default_key = key
        self.name = param or ""
        self.required = required
        self.doc = doc

    def __set_name__(self, owner: type, name: str) -> None:
        if not self.name:
            self.name = name
        if self.default_key is None and not self.required:
            self.default_key = self.name

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return obj.read(self.name)

    def __set__(self, obj: Any, value: Any) -> None:
        obj.write(self.name, value)

    @property
    def param(self) -> Param:
        """The parameter that renames this port's blackboard key."""
        default = REQUIRED if self.default_key is None else self.default_key
        return Param(
            str,
            default,
            doc=f"blackboard key ({self.direction}) {self.doc}".strip(),
            name=self.name,
        )

    def check_key(self, value: Any, *, scoped: bool = False) -> str | None:
        """What is wrong with a key name given in the mission, or None; `scoped` also accepts
        a subtree call's own keys (/pick-1/target), as the builder passes them."""
        if scoped and isinstance(value, str) and SCOPED_KEY_PATTERN.match(value):
            return None
        if not isinstance(value, str) or not KEY_PATTERN.match(value):
            return f"expected a blackboard key name like 'objects', got {_describe(value)}"
        return None

    def describe(self, key: str | None = None) -> str:
        """One line for listings: 'output -> objects: list  detected objects'."""
        shown = key or self.default_key or "<required>"
        arrow = "<-" if self.direction == "input" else "->"
        text = f"{self.name} {arrow} {shown}: {type_label(self.kind)}"
        return f"{text}  {self.doc}" if self.doc else text


class Input(Port):
    """A blackboard key the node reads; reading the attribute returns the value."""

    direction = "input"

    def __set__(self, obj: Any, value: Any) -> None:
        raise AttributeError(f"'{self.name}' is a blackboard input; nodes cannot write it")


class Output(Port):
    """A blackboard key the node writes; assigning the attribute stores the value."""

    direction = "output"

    def __get__(self, obj: Any, owner: type | None = None) -> Any:
        if obj is None:
            return self
        return obj.read(self.name)
