"""The node registry: every node type and plugin section a mission can use.

Fed by the built-in composites/decorators, by entry points in the group `arborist.plugins`
(each names a node class, a `Section`, or a module of them) and by plugin folders a mission
names. Each class is checked when registered; a `PluginError` names the plugin, the node type
and what is wrong.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import inspect
import re
import sys
import types
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import py_trees

from arborist.behaviours.failures import check_codes
from arborist.behaviours.node import DecoratorNode, Node
from arborist.behaviours.resources import check_resource_names
from arborist.mission.builtins import builtin_types
from arborist.mission.errors import suggest
from arborist.mission.sections import Section
from arborist.mission.types import NodeType
from arborist.signals import is_signal

ENTRY_POINT_GROUP = "arborist.plugins"
TYPE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
#: Top-level mission keys the engine itself reads; plugin sections may claim world and camera.
CORE_KEYS = (
    "name",
    "description",
    "robot",
    "device",
    "world",
    "camera",
    "rate_hz",
    "timeout_s",
    "plugins",
    "include",
    "subtrees",
    "blackboard",
    "tree",
)
CLAIMABLE_KEYS = ("world", "camera")
#: Names a node's parameters and ports may not use (structure, or py_trees/engine attributes).
RESERVED_PARAMS = frozenset(
    {
        "name",
        "child",
        "children",
        "type",
        "status",
        "parent",
        "id",
        "logger",
        "blackboard",
        "context",
        "params",
        "keys",
        "feedback_message",
        "iterator",
        "decorated",
        "qualified_name",
        "blackbox_level",
        "subtree",
    }
)


class PluginError(ValueError):
    """A plugin is malformed; the message names the plugin, the node type and the problem."""


@functools.cache
def _internal_names() -> dict[str, str]:
    """The private methods the node base classes use themselves, by name -> defining class:
    a plugin that defines one of them (e.g. its own `_release_resources`) breaks the base."""
    names: dict[str, str] = {}
    for base in Node.__mro__:
        if base.__module__.startswith("arborist."):
            for name, value in vars(base).items():
                if name.startswith("_") and not name.startswith("__") and callable(value):
                    names.setdefault(name, base.__name__)
    return names


def _shadowing_problem(cls: type) -> str | None:
    internal = _internal_names()
    for klass in cls.__mro__:
        if klass is Node or not (isinstance(klass, type) and issubclass(klass, Node)):
            continue
        if klass.__module__.startswith("arborist.behaviours."):
            continue  # the base classes themselves
        for name in vars(klass):
            if name in internal:
                return (
                    f"defines {name}, which arborist.behaviours.{internal[name]} uses itself "
                    "(claiming and handing back its resources); give it another name"
                )
    return None


def _lifecycle_problem(cls: type) -> str | None:
    base = DecoratorNode if issubclass(cls, DecoratorNode) else Node
    if cls.update is base.update or cls.update is py_trees.behaviour.Behaviour.update:
        return "does not implement update() -> Status"
    expected = {"update": 1, "initialise": 1, "terminate": 2}
    for method, count in expected.items():
        function = getattr(cls, method)
        try:
            parameters = list(inspect.signature(function).parameters.values())
        except (TypeError, ValueError):
            continue
        required = [
            p
            for p in parameters
            if p.default is p.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
        ]
        if len(required) != count:
            wanted = "self, new_status" if count == 2 else "self"
            return f"{method}() must take ({wanted})"
    setup = inspect.signature(cls.setup).parameters.values()
    if not any(p.kind == p.VAR_KEYWORD for p in setup):
        return "setup() must accept **kwargs"
    return None


def node_type_from_class(cls: Any, plugin: str) -> NodeType:
    """Check a node class and describe it as a NodeType; PluginError says what is wrong."""
    label = getattr(cls, "__qualname__", repr(cls))
    if not (inspect.isclass(cls) and issubclass(cls, Node | DecoratorNode)):
        raise PluginError(
            f"plugin '{plugin}': {label} is not a node class "
            "(subclass arborist.behaviours.Node or DecoratorNode)"
        )
    type_name = cls.type_name
    where = f"plugin '{plugin}': node '{type_name or '?'}' ({cls.__module__}.{label})"
    if not isinstance(type_name, str) or not TYPE_NAME.match(type_name):
        raise PluginError(
            f"{where}: type_name must be lower_snake_case text like 'grasp', got {type_name!r}"
        )
    if not (cls.__doc__ or "").strip():
        raise PluginError(f"{where}: needs a docstring (it is the node's help text)")
    problem = _lifecycle_problem(cls) or _shadowing_problem(cls)
    if problem:
        raise PluginError(f"{where}: {problem}")
    seen: set[str] = set()
    for name in [*cls.declared_params, *cls.declared_inputs, *cls.declared_outputs]:
        if name in RESERVED_PARAMS:
            raise PluginError(f"{where}: parameter '{name}' is a reserved name")
        if name in seen:
            raise PluginError(f"{where}: '{name}' is declared twice (parameter and port)")
        seen.add(name)
    problem = check_resource_names(cls.resources) or check_codes(cls.failure_codes)
    if problem:
        raise PluginError(f"{where}: {problem}")
    for name, param in cls.declared_params.items():
        if not param.required:
            _, issue = param.check(param.default)
            if issue:
                raise PluginError(f"{where}: default of parameter '{name}': {issue}")
    kind = "decorator" if issubclass(cls, DecoratorNode) else "leaf"

    if kind == "decorator":

        def factory(name, params, keys, children, context):
            return cls(children[0], name, params=params, keys=keys, context=context)
    else:

        def factory(name, params, keys, children, context):
            return cls(name, params=params, keys=keys, context=context)

    return NodeType(
        name=type_name,
        doc=inspect.cleandoc(cls.__doc__),
        kind=kind,
        params=dict(cls.declared_params),
        inputs=dict(cls.declared_inputs),
        outputs=dict(cls.declared_outputs),
        factory=factory,
        plugin=plugin,
        source=f"{cls.__module__}.{label}",
        node_class=cls,
    )


class Registry:
    """Node types and sections by name. `default_registry()` gives the usual one."""

    def __init__(self) -> None:
        self._types: dict[str, NodeType] = {}
        self._sections: dict[str, tuple[Section, str]] = {}
        self.problems: list[str] = []

    def copy(self) -> Registry:
        """An independent registry with the same contents (missions add folders to a copy)."""
        other = Registry()
        other._types = dict(self._types)
        other._sections = dict(self._sections)
        other.problems = list(self.problems)
        return other

    # -- registration -------------------------------------------------------------------------

    def add_type(self, node_type: NodeType) -> None:
        """Register a NodeType; a name already taken by another definition is a PluginError."""
        existing = self._types.get(node_type.name)
        if existing is not None:
            if existing.source == node_type.source:
                return
            raise PluginError(
                f"plugin '{node_type.plugin}': node '{node_type.name}' ({node_type.source}) "
                f"is already registered by plugin '{existing.plugin}' ({existing.source})"
            )
        self._types[node_type.name] = node_type

    def register_node(self, cls: type, plugin: str) -> NodeType:
        """Check and register one node class."""
        node_type = node_type_from_class(cls, plugin)
        self.add_type(node_type)
        return node_type

    def register_section(self, section: Section, plugin: str) -> None:
        """Register a top-level mission section."""
        if not isinstance(section, Section):
            raise PluginError(f"plugin '{plugin}': {section!r} is not an arborist Section")
        if not TYPE_NAME.match(section.name):
            raise PluginError(f"plugin '{plugin}': section name {section.name!r} is not a name")
        if section.name in CORE_KEYS and section.name not in CLAIMABLE_KEYS:
            raise PluginError(f"plugin '{plugin}': section '{section.name}' is a core mission key")
        existing = self._sections.get(section.name)
        if existing is not None and existing[0] is not section:
            raise PluginError(
                f"plugin '{plugin}': section '{section.name}' is already registered by "
                f"plugin '{existing[1]}'"
            )
        self._sections[section.name] = (section, plugin)

    def register(self, obj: Any, plugin: str) -> None:
        """Register a node class, a Section, or every node class and Section of a module."""
        if isinstance(obj, types.ModuleType):
            self.register_module(obj, plugin)
        elif isinstance(obj, Section):
            self.register_section(obj, plugin)
        else:
            self.register_node(obj, plugin)

    def register_module(self, module: types.ModuleType, plugin: str) -> None:
        """Register the node classes defined in a module and the Sections it holds."""
        for value in list(vars(module).values()):
            if isinstance(value, Section):
                self.register_section(value, plugin)
            elif (
                inspect.isclass(value)
                and issubclass(value, Node | DecoratorNode)
                and value.__module__ == module.__name__
                and value.type_name
            ):
                self.register_node(value, plugin)

    def load_entry_points(self, group: str = ENTRY_POINT_GROUP, *, cached: bool = False) -> None:
        """Register every entry point of the group; failures go to `problems`, named.

        cached: take the list of entry points from the cache of the last start when nothing
        was installed or removed since (arborist.mission.plugin_index), instead of reading
        every installed distribution.
        """
        from arborist.mission import plugin_index

        found = plugin_index.entry_points(group) if cached else plugin_index.scan(group)
        for name, value in found:
            plugin = f"{name} ({value})"
            try:
                self.register(plugin_index.load(value), plugin)
            except PluginError as error:
                self.problems.append(str(error))
            except BaseException as error:  # a third-party import failure must not stop arborist
                if is_signal(error):
                    raise
                self.problems.append(f"plugin '{plugin}': cannot load: {_raised(error)}")

    def load_folder(self, folder: Path) -> list[str]:
        """Import every .py file in a folder as a plugin module; returns the problems found."""
        problems: list[str] = []
        digest = hashlib.sha1(str(folder.resolve()).encode()).hexdigest()[:10]
        for path in sorted(folder.glob("*.py")):
            if path.name.startswith("_"):
                continue
            module_name = f"arborist_mission_plugins_{digest}.{path.stem}"
            plugin = str(path)
            try:
                module = sys.modules.get(module_name) or _import_file(module_name, path)
                self.register_module(module, plugin)
            except PluginError as error:
                problems.append(str(error))
            except BaseException as error:  # user code: report, do not crash validation
                if is_signal(error):
                    raise
                problems.append(f"plugin '{plugin}': cannot import: {_raised(error)}")
        return problems

    # -- lookup -------------------------------------------------------------------------------

    def get(self, name: str) -> NodeType | None:
        """The node type of that name, or None."""
        return self._types.get(name)

    def names(self) -> list[str]:
        """All node type names, sorted."""
        return sorted(self._types)

    def node_types(self) -> list[NodeType]:
        """All node types, sorted by name."""
        return [self._types[n] for n in self.names()]

    def section(self, name: str) -> Section | None:
        """The plugin section of that name, or None."""
        entry = self._sections.get(name)
        return entry[0] if entry else None

    def sections(self) -> dict[str, Section]:
        """All plugin sections by name."""
        return {name: entry[0] for name, entry in sorted(self._sections.items())}

    def suggestion(self, name: str, extra: Iterable[str] = ()) -> str:
        """' (did you mean ...?)' for a misspelt node type, or ''."""
        return suggest(name, [*self._types, *extra])


def _raised(error: BaseException) -> str:
    """What a plugin raised, in words: 'SystemExit(7) (the plugin called sys.exit)'."""
    if isinstance(error, SystemExit):
        return f"SystemExit({error.code!r}) (the plugin's code called sys.exit while importing)"
    if isinstance(error, RecursionError | MemoryError):
        return f"{type(error).__name__} while importing"
    return f"{type(error).__name__}: {error}"


def _import_file(module_name: str, path: Path) -> types.ModuleType:
    package = module_name.rsplit(".", 1)[0]
    if package not in sys.modules:
        sys.modules[package] = types.ModuleType(package)
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[module_name]
        raise
    return module


def builtin_registry() -> Registry:
    """A registry with only the built-in composites and decorators."""
    registry = Registry()
    for node_type in builtin_types():
        registry.add_type(node_type)
    return registry


_DEFAULT: Registry | None = None


def default_registry(refresh: bool = False) -> Registry:
    """Built-ins plus every `arborist.plugins` entry point, loaded once per process.

    Returns a copy, so callers may add folders without affecting others.
    """
    global _DEFAULT
    if _DEFAULT is None or refresh:
        registry = builtin_registry()
        registry.load_entry_points(cached=True)
        _DEFAULT = registry
    return _DEFAULT.copy()
