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

A node that commands a device lists it in `resources` (`("arm", "gripper")`): it holds them
while it runs (a second claimant fails with `resource_busy`), and when it is halted (stopped
while running, new status INVALID) the base class stops what it started before `terminate()`
runs (`halt()`: the arm holds its measured pose with no velocity feed-forward, the gripper goes
back to its state before the node began). A node lists the reason codes it can fail with in
`failure_codes` and fails through `self.fail(text, code=...)`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import py_trees
from arborist.behaviours.failures import GENERIC, next_stamp
from arborist.behaviours.params import REQUIRED, Input, Output, Param, Port, check_type
from arborist.behaviours.resources import ARM, BUSY, GRIPPER
from py_trees.common import Access, Status

if TYPE_CHECKING:
    from arborist.mission.context import Context

__all__ = ["NODE_BASES", "DecoratorNode", "Input", "Node", "Output", "Param", "Status"]


class _Declared:
    """Shared machinery: declarations gathered per class, validated params, blackboard ports."""

    type_name: ClassVar[str] = ""
    resources: ClassVar[tuple[str, ...]] = ()
    """What the node commands: "arm", "gripper", "camera" or a plugin's own resource."""
    failure_codes: ClassVar[tuple[str, ...]] = ()
    """The reason codes `fail(..., code=)` may give besides the generic "failed"."""
    failure_code: str | None = None
    failure_stamp: int = 0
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
        # A subclass adds to what its bases command and fail with (MotionSkill: "arm").
        cls.resources = _union(cls, "resources")
        cls.failure_codes = _union(cls, "failure_codes")

    @classmethod
    def ports(cls) -> dict[str, Port]:
        """Inputs and outputs by parameter name."""
        return {**cls.declared_inputs, **cls.declared_outputs}

    @classmethod
    def possible_failures(cls, params: Mapping[str, Any] | None = None) -> frozenset[str]:
        """Every reason code this node can fail with, given its mission parameters."""
        codes = {GENERIC, *cls.failure_codes}
        if cls.resources:
            codes.add(BUSY)
        return frozenset(codes)

    def record_failure(self, code: str) -> None:
        """Note why this node fails (stamped, for `recover:`); an undeclared code is a bug."""
        if code not in self.possible_failures(self.params):
            declared = ", ".join(sorted(self.possible_failures(self.params)))
            raise ValueError(
                f"node '{self.name}' ({self.type_name}): failure code '{code}' is not declared "
                f"in {type(self).__name__}.failure_codes (it can fail with: {declared})"
            )
        self.failure_code = code
        self.failure_stamp = next_stamp()

    def fail(self, reason: str, *, code: str = GENERIC) -> Status:
        """Say why (the run report's reason) and with which code; returns FAILURE."""
        self.feedback_message = reason
        self.record_failure(code)
        return Status.FAILURE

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
            problem = port.check_key(key, scoped=True)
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


def _union(cls: type, attribute: str) -> tuple[str, ...]:
    """The names `attribute` lists on cls and its bases, bases first, without repeats."""
    names: dict[str, None] = {}
    for klass in reversed(cls.__mro__):
        for name in vars(klass).get(attribute, ()):
            names[name] = None
    return tuple(names)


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
        self._gripper_safe: str | None = None

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' tick, with the node's resources claimed when it starts."""
        if self.status != Status.RUNNING:
            self.failure_code, self.failure_stamp = None, 0
            problem = self._claim_resources()
            if problem is not None:
                self.fail(problem, code=BUSY)
                self.stop(Status.FAILURE)
                yield self
                return
        yield from super().tick()

    def stop(self, new_status: Status) -> None:
        """py_trees' stop: a halted node first stops its devices; resources are released."""
        try:
            if new_status == Status.INVALID and self.status == Status.RUNNING:
                self.halt()
            elif new_status == Status.FAILURE and self.failure_code is None:
                self.record_failure(GENERIC)
            super().stop(new_status)
        finally:
            self._release_resources()

    def halt(self) -> None:
        """Stop what this node started; runs when it is halted, before terminate().

        The default acts on the declared resources: "arm" holds the measured pose with zero
        velocity feed-forward (Robot.stop), "gripper" is sent back to the state it was last
        commanded to before this node started. Override it for a plugin's own resource (and
        call super().halt()).
        """
        robot = getattr(self._context, "robot", None)
        if robot is None:
            return
        if ARM in self.resources:
            robot.stop()
        if GRIPPER in self.resources:
            self._restore_gripper(robot)

    def _claim_resources(self) -> str | None:
        owners = getattr(self._context, "owners", None)
        if owners is None or not self.resources:
            return None
        problem = owners.claim(self, self.resources)
        if problem is None and GRIPPER in self.resources:
            self._gripper_safe = _last_gripper_command(self._context.robot)
        return problem

    def _release_resources(self) -> None:
        owners = getattr(self._context, "owners", None)
        if owners is not None:
            owners.release(self)

    def _restore_gripper(self, robot: Any) -> None:
        safe = self._gripper_safe
        if safe is None or _last_gripper_command(robot) == safe:
            return
        robot.open_gripper() if safe == "open_gripper" else robot.close_gripper()


def _last_gripper_command(robot: Any) -> str | None:
    """'open_gripper' / 'close_gripper': the robot's newest gripper command, or None."""
    for command in reversed(getattr(robot, "commands", ())):
        if command.name in ("open_gripper", "close_gripper"):
            return command.name
    return None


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

    def tick(self) -> Iterator[py_trees.behaviour.Behaviour]:
        """py_trees' tick; a fresh start forgets the previous failure's code."""
        if self.status != Status.RUNNING:
            self.failure_code, self.failure_stamp = None, 0
        yield from super().tick()


NODE_BASES: tuple[type, ...] = (Node, DecoratorNode)
