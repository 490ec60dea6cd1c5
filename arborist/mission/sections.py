"""Top-level mission sections declared by plugins (e.g. `sorting:`, `world:`, `camera:`).

A plugin declares a section with a `Section`: its name, a validator that reports problems through
a `Scope` (so they carry file:line:col), an optional builder that turns the validated value into a
resource on the run context at run start, and an optional JSON Schema fragment for editors.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import msgspec

from arborist.mission.errors import Scope

if TYPE_CHECKING:
    from arborist.mission.context import Context

Validator = Callable[[Any, Scope], None]
Builder = Callable[[Any, "Context"], Any]


class Section(msgspec.Struct, frozen=True):
    """A top-level mission section a plugin owns.

    validate(value, scope): report every problem with `scope.error(message, *subpath)`;
        relative paths resolve against `scope.base_dir`. Must not raise on bad input.
    build(value, context): called once per run before the tree is built; the return value is
        stored as `context.resources[name]`. For `world` and `camera`, a text value arrives as
        an absolute path.
    """

    name: str
    doc: str
    validate: Validator | None = None
    build: Builder | None = None
    schema: dict[str, Any] = msgspec.field(default_factory=dict)
    required: bool = False
