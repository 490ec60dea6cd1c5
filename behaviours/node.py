"""The base classes for writing a node: `Node` (a leaf) and `DecoratorNode` (one child).

A node is a py_trees behaviour that declares its type name, parameters and blackboard ports as
class attributes, and reaches the robot through `self.context`:

    class Wait(Node):
        '''Wait in robot time.'''
        type_name = "wait"
        seconds = Param(float, unit="s", minimum=0.0, doc="how long to wait")

        def initialise(self) -> None:
            self.until_s = self.context.now() + self.seconds

        def update(self) -> Status:
            return Status.SUCCESS if self.context.now() >= self.until_s else Status.RUNNING

The mission loader validates the YAML parameters against the declarations before the node is
built, so inside the lifecycle methods every parameter already has the right type and range.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import py_trees
from arborist.behaviours.params import REQUIRED, Input, Output, Param, Port, check_type
from py_trees.common import Access, Status

if TYPE_CHECKING:
    from arborist.mission.context import Context

__all__ = ["NODE_BASES", "DecoratorNode", "Input", "Node", "Output", "Param", "Status"]


class _Declared:
    """Shared machinery: declarations gathered per class, validated params, blackboard ports."""

    type_name: ClassVar[str] = ""
    declared_params: ClassVar[dict[str, Param]] = {}
    declared_inputs: ClassVar[dict[str, Input]] = {}
    declared_outputs: ClassVar[dict[str, Output]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        params: dict[str, Param] = {}
        inputs: dict[str, Input] = {}
        outputs: dict[str, Output] = {}
        for klass in reversed(cls.__mro__):
            for value in vars(klass).values():
                if isinstance(value, Param):
                    params[value.name] = value
                elif isinstance(value, Input):
                    inputs[value.name] = value
                elif isinstance(value, Output):
                    outputs[value.name] = value
        cls.declared_params = params
        cls.declared_inputs = inputs
        cls.declared_outputs = outputs

    @classmethod
    def ports(cls) -> dict[str, Port]:
        """Inputs and outputs by parameter name."""
        return {**cls.declared_inputs, **cls.declared_outputs}

    def _bind(
        self,
        params: Mapping[str, Any] | None,
        keys: Mapping[str, str] | None,
        context: Context | None,
    ) -> None:
        given = dict(params or {})
        given_keys = dict(keys or {})
        values: dict[str, Any] = {}
        where = f"node '{self.name}' ({self.type_name})"
        for name, param in self.declared_params.items():
            if name in given:
                value, problem = param.check(given.pop(name))
                if problem:
                    raise ValueError(f"{where}: parameter '{name}': {problem}")
                values[name] = value
            elif param.required:
                raise ValueError(f"{where}: missing parameter '{name}'")
            else:
                values[name] = param.default
        resolved: dict[str, str] = {}
        for name, port in self.ports().items():
            key = given_keys.pop(name, given.pop(name, port.default_key))
            if key is None or key is REQUIRED:
                raise ValueError(f"{where}: missing blackboard key parameter '{name}'")
            problem = port.check_key(key)
            if problem:
                raise ValueError(f"{where}: parameter '{name}': {problem}")
            resolved[name] = key
        unknown = sorted(set(given) | set(given_keys))
        if unknown:
            raise ValueError(f"{where}: unknown parameter(s) {', '.join(unknown)}")
        self.params: dict[str, Any] = values
        self.keys: dict[str, str] = resolved
        self._context = context
        self.blackboard = self.attach_blackboard_client(name=self.name)  # type: ignore[attr-defined]
        for name in self.declared_inputs:
            self.blackboard.register_key(key=resolved[name], access=Access.READ)
        for name in self.declared_outputs:
            self.blackboard.register_key(key=resolved[name], access=Access.WRITE)

    @property
    def context(self) -> Context:
        """The run context: robot, arm, description, mission, seed, report, resources."""
        if self._context is None:
            raise RuntimeError(
                f"node '{self.name}' ({self.type_name}) has no context; "
                "build it through arborist.mission.build_tree"
            )
        return self._context

    def read(self, port: str) -> Any:
        """The blackboard value behind a declared port; KeyError names the node and key."""
        key = self.keys[port]
        try:
            value = self.blackboard.get(key)
        except KeyError:
            raise KeyError(
                f"node '{self.name}' ({self.type_name}): blackboard key '{key}' "
                f"(port '{port}') has no value yet"
            ) from None
        return self._checked(port, key, value)

    def _checked(self, port: str, key: str, value: Any) -> Any:
        declared = self.ports()[port]
        if declared.kind is object:
            return value
        value, problem = check_type(declared.kind, value)
        if problem:
            raise TypeError(
                f"node '{self.name}' ({self.type_name}): blackboard key '{key}' "
                f"(port '{port}'): {problem}"
            )
        return value

    def write(self, port: str, value: Any) -> None:
        """Store a value under a declared output port's blackboard key."""
        if port not in self.declared_outputs:
            raise AttributeError(f"node '{self.name}': '{port}' is not an output port")
        key = self.keys[port]
        self.blackboard.set(key, self._checked(port, key, value))

    def has(self, port: str) -> bool:
        """Whether the blackboard holds a value for this port's key."""
        return self.blackboard.exists(self.keys[port])


class Node(_Declared, py_trees.behaviour.Behaviour):
    """Base class of a leaf node; implement update() and, as needed, initialise/terminate/setup.

    Construct through the mission builder, or directly in tests:
    `Wait(params={"seconds": 1.0}, context=ctx)`. Bad parameters raise ValueError.
    """

    def __init__(
        self,
        name: str | None = None,
        *,
        params: Mapping[str, Any] | None = None,
        keys: Mapping[str, str] | None = None,
        context: Context | None = None,
    ):
        super().__init__(name or self.type_name or type(self).__name__)
        self._bind(params, keys, context)


class DecoratorNode(_Declared, py_trees.decorators.Decorator):
    """Base class of a node with exactly one child (`self.decorated`); implement update()."""

    def __init__(
        self,
        child: py_trees.behaviour.Behaviour,
        name: str | None = None,
        *,
        params: Mapping[str, Any] | None = None,
        keys: Mapping[str, str] | None = None,
        context: Context | None = None,
    ):
        super().__init__(name=name or self.type_name or type(self).__name__, child=child)
        self._bind(params, keys, context)


NODE_BASES: tuple[type, ...] = (Node, DecoratorNode)
