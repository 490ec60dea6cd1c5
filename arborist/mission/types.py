"""What the registry holds per node type (`NodeType`) and a parsed mission node (`NodeSpec`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Literal

import msgspec
import py_trees

from arborist.behaviours.params import Input, Output, Param, Port
from arborist.yamlsource import Mark

if TYPE_CHECKING:
    from arborist.mission.context import Context
    from arborist.mission.errors import Scope

Kind = Literal["leaf", "decorator", "composite"]
Factory = Callable[
    [str, dict[str, Any], dict[str, str], list[py_trees.behaviour.Behaviour], "Context | None"],
    py_trees.behaviour.Behaviour,
]


class NodeType(msgspec.Struct, frozen=True):
    """A node type usable in missions: its declarations and how to build it.

    factory(name, params, keys, children, context) returns the py_trees behaviour; `params` are
    validated values (defaults filled in), `keys` the blackboard key of each port.
    check(spec, scope), if given, checks rules across parameters and children.
    node_class: the plugin's node class (None for the built-in composites and decorators);
    its `resources` and failure codes are what the load-time checks read.
    """

    name: str
    doc: str
    kind: Kind
    params: Mapping[str, Param]
    inputs: Mapping[str, Input]
    outputs: Mapping[str, Output]
    factory: Factory
    plugin: str
    source: str
    check: Callable[[NodeSpec, Scope], None] | None = None
    node_class: type | None = None
    own_failures: frozenset[str] = frozenset()
    """Codes a built-in type fails with itself (beyond what its children give)."""

    @property
    def resources(self) -> tuple[str, ...]:
        """What a node of this type commands ("arm", "gripper", ...)."""
        return tuple(getattr(self.node_class, "resources", ()))

    def failures(self, params: Mapping[str, Any]) -> frozenset[str]:
        """The reason codes a node of this type can fail with itself, given its parameters."""
        if self.node_class is not None:
            return frozenset(self.node_class.possible_failures(params))
        return self.own_failures

    @property
    def ports(self) -> dict[str, Port]:
        """Inputs and outputs by the parameter that renames them."""
        return {**self.inputs, **self.outputs}

    @property
    def summary(self) -> str:
        """The first line of the docstring."""
        return self.doc.strip().splitlines()[0] if self.doc.strip() else ""


class NodeSpec(msgspec.Struct):
    """One parsed node of a mission tree, before it becomes a py_trees behaviour.

    For a subtree reference, `type` is "subtree" and `subtree` names it; `node_type` is None.
    `path` is where the node stands in its file (for error marks).
    """

    type: str
    name: str
    mark: Mark
    path: tuple[str | int, ...]
    node_type: NodeType | None = None
    params: dict[str, Any] = msgspec.field(default_factory=dict)
    keys: dict[str, str] = msgspec.field(default_factory=dict)
    children: list[NodeSpec] = msgspec.field(default_factory=list)
    subtree: str | None = None
    conditions: Any = None
    """Its parsed conditions and post-actions (arborist.mission.conditions.Conditions) or None."""
    scoped: bool = False
    """For a subtree call: whether it has its own blackboard scope (the long form)."""
    ports: dict[str, str] = msgspec.field(default_factory=dict)
    """For a scoped call: the subtree's key -> the caller's key."""
    port_marks: dict[str, Mark] = msgspec.field(default_factory=dict)
    auto_remap: bool = False
    on_path: tuple[str | int, ...] = ()
    """For `recover:`, where its `on:` mapping is written (for error marks)."""

    def walk(self):
        """This node and its written descendants, depth first (subtrees not expanded)."""
        yield self
        for child in self.children:
            yield from child.walk()
