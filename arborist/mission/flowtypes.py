"""The types the mission checker gives blackboard keys and expressions ("bool", "int", ...).

Apart from the expression language (arborist.mission.expressions) so that the data-flow check
of a mission without conditions does not import the expression parser.
"""

from __future__ import annotations

from typing import Any

# Types, as the checker names them.
BOOL, INT, FLOAT, STR, LIST, DICT, NULL, ANY = (
    "bool",
    "int",
    "float",
    "str",
    "list",
    "dict",
    "null",
    "any",
)
NUMBERS = (INT, FLOAT)


def type_of_value(value: Any) -> str:
    """The checker's type of a Python value (the mission's initial blackboard values)."""
    if value is None:
        return NULL
    for kind, name in _VALUE_TYPES:  # bool before int: a boolean is not a number here
        if isinstance(value, kind):
            return name
    return ANY


_VALUE_TYPES = ((bool, BOOL), (int, INT), (float, FLOAT), (str, STR), (list, LIST), (dict, DICT))


def type_of_kind(kind: Any) -> str:
    """The checker's type of a declared port kind (bool, int, float, str, list[...], dict)."""
    import typing

    origin = typing.get_origin(kind) or kind
    return {bool: BOOL, int: INT, float: FLOAT, str: STR, list: LIST, dict: DICT}.get(origin, ANY)
