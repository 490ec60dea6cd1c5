"""Plugin discovery (entry points, folders), registration checks and plugin sections."""

from __future__ import annotations

import importlib

import pytest
from arborist.behaviours import Node, Param, Status
from test_mission_support import generic_registry, write

from arborist.mission import (
    PluginError,
    Registry,
    Section,
    builtin_registry,
    run_mission,
    validate_mission,
)

PLUGIN_SOURCE = '''
from arborist.behaviours import Node, Output, Param, Status
from arborist.mission import Section


class Shout(Node):
    """Put an upper-cased word on the blackboard."""

    type_name = "shout"
    word = Param(str, doc="what to shout")
    output = Output(str, key="shouted")

    def update(self) -> Status:
        self.output = self.word.upper()
        return Status.SUCCESS


def _check_greeting(value, scope):
    if not isinstance(value, dict) or not isinstance(value.get("text"), str):
        scope.error("greeting: expected {text: ...}")
    elif len(value["text"]) > 5:
        scope.error("greeting: text longer than 5 characters", "text")


GREETING = Section(
    "greeting",
    "a greeting the run context carries",
    validate=_check_greeting,
    build=lambda value, context: value["text"] * 2,
)
'''


def make_distribution(site, name="shoutplug"):
    """A tiny installed distribution whose entry point names a plugin module."""
    write(site, f"{name}/__init__.py", PLUGIN_SOURCE)
    write(
        site,
        f"{name}-1.0.dist-info/METADATA",
        f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n",
    )
    write(
        site,
        f"{name}-1.0.dist-info/entry_points.txt",
        f"[arborist.plugins]\nshout = {name}\n",
    )


def test_entry_point_plugin_is_discovered(tmp_path, monkeypatch):
    make_distribution(tmp_path / "site")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    importlib.invalidate_caches()
    registry = builtin_registry()
    registry.load_entry_points()
    assert registry.problems == []
    shout = registry.get("shout")
    assert shout is not None and shout.plugin.startswith("shout (shoutplug)")
    assert registry.section("greeting") is not None


def test_generic_behaviours_are_declared_as_entry_points():
    registry = generic_registry()
    for name in ("wait", "timeout", "for_each", "check", "exists", "set", "log", "succeed", "fail"):
        assert registry.get(name) is not None, name
        assert registry.get(name).plugin != "arborist (built-in)"


def test_folder_plugin_and_its_section_work_end_to_end(tmp_path):
    write(tmp_path, "plugins/shout.py", PLUGIN_SOURCE)
    mission = write(
        tmp_path,
        "m.yaml",
        """
        plugins: plugins
        greeting: {text: hi}
        tree:
          sequence:
            - shout: {word: hey}
            - check: {key: shouted, value: HEY}
        """,
    )
    registry = generic_registry()
    _, issues = validate_mission(mission, registry)
    assert issues == []
    assert registry.get("shout") is None, "folder plugins must not leak into the caller's registry"
    seen = {}

    def observer(snapshot):
        seen["resources"] = dict(snapshot.root.children[0].context.resources)

    result = run_mission(
        mission,
        device="mock",
        registry=registry,
        report_path=tmp_path / "r.json",
        observers=[observer],
    )
    assert result.outcome == "success", result.reason
    assert seen["resources"] == {"greeting": "hihi"}


def test_section_validator_reports_with_positions(tmp_path):
    write(tmp_path, "plugins/shout.py", PLUGIN_SOURCE)
    mission = write(
        tmp_path, "m.yaml", "plugins: plugins\ngreeting:\n  text: too long\ntree: succeed\n"
    )
    _, issues = validate_mission(mission, generic_registry())
    assert [(i.line, i.column, i.message) for i in issues] == [
        (3, 9, "greeting: text longer than 5 characters")
    ]


def test_unknown_type_from_a_folder_plugin_gets_a_suggestion(tmp_path):
    write(tmp_path, "plugins/shout.py", PLUGIN_SOURCE)
    mission = write(tmp_path, "m.yaml", "plugins: plugins\ntree: {shuot: {word: a}}\n")
    _, issues = validate_mission(mission, generic_registry())
    assert [i.message for i in issues] == ["unknown node type 'shuot' (did you mean 'shout'?)"]


class Good(Node):
    """A fine node."""

    type_name = "good"
    speed = Param(float, 1.0, minimum=0.0)

    def update(self) -> Status:
        return Status.SUCCESS


def _node(**attributes):
    body = {"__doc__": "A node.", "type_name": "x", "update": lambda self: Status.SUCCESS}
    body.update(attributes)
    return type("Bad", (Node,), body)


@pytest.mark.parametrize(
    ("cls", "problem"),
    [
        (object, "is not a node class"),
        (_node(type_name="Grasp It"), "type_name must be lower_snake_case"),
        (_node(__doc__=None), "needs a docstring"),
        (_node(update=Node.update), "does not implement update()"),
        (_node(update=lambda self, extra: Status.SUCCESS), "update() must take (self)"),
        (_node(terminate=lambda self: None), "terminate() must take (self, new_status)"),
        (_node(setup=lambda self: None), "setup() must accept **kwargs"),
        (_node(name=Param(str, "x")), "parameter 'name' is a reserved name"),
        (_node(speed=Param(float, -1.0, minimum=0.0)), "default of parameter 'speed'"),
        # a helper named as one of the base class's own (place's `_release` once broke the sort)
        (_node(_release_resources=lambda self: None), "defines _release_resources, which"),
    ],
)
def test_registration_checks_name_the_plugin_node_and_problem(cls, problem):
    with pytest.raises(PluginError) as raised:
        Registry().register(cls, "acme")
    message = str(raised.value)
    assert message.startswith("plugin 'acme':") and problem in message


def test_duplicate_type_names_from_different_plugins_are_refused():
    registry = Registry()
    registry.register(Good, "first")
    registry.register(Good, "first")  # the same class again is harmless
    clash = type(
        "Good",
        (Node,),
        {"__doc__": "Other.", "type_name": "good", "update": lambda self: Status.SUCCESS},
    )
    with pytest.raises(PluginError, match="already registered by plugin 'first'"):
        registry.register(clash, "second")


def test_a_broken_entry_point_is_a_named_problem_not_a_crash(tmp_path, monkeypatch):
    site = tmp_path / "site"
    write(site, "badplug/__init__.py", "import does_not_exist\n")
    write(
        site,
        "badplug-1.0.dist-info/METADATA",
        "Metadata-Version: 2.1\nName: badplug\nVersion: 1.0\n",
    )
    write(site, "badplug-1.0.dist-info/entry_points.txt", "[arborist.plugins]\nbad = badplug\n")
    monkeypatch.syspath_prepend(str(site))
    importlib.invalidate_caches()
    registry = builtin_registry()
    registry.load_entry_points()
    assert any("bad (badplug)" in p and "ModuleNotFoundError" in p for p in registry.problems)


def test_sections_cannot_take_core_keys():
    with pytest.raises(PluginError, match="section 'tree' is a core mission key"):
        Registry().register(Section("tree", "no"), "acme")
    Registry().register(Section("world", "the skills' world"), "acme")
