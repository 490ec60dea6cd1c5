"""Validation: every kind of mission error, with its file, line and column, all at once."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_mission_support import ROOT, generic_registry, write

from arborist.mission import validate_mission

EMPTY_WORLD = (ROOT / "missions" / "worlds" / "empty.yaml").read_text()

DATA_FOLDERS = {"robots", "worlds", "cameras"}


@pytest.fixture(scope="module")
def registry():
    return generic_registry()


def issues_of(tmp_path: Path, text: str, registry, name: str = "m.yaml") -> list[str]:
    path = write(tmp_path, name, text)
    _, issues = validate_mission(path, registry)
    return [f"{i.line}:{i.column}: {i.message}" for i in issues]


def mission_files() -> list[Path]:
    """Mission files: YAML under missions/ outside the data folders, with a top-level tree:."""
    found = []
    for path in sorted((ROOT / "missions").rglob("*.yaml")):
        if DATA_FOLDERS & set(path.relative_to(ROOT / "missions").parts[:-1]):
            continue
        if path.read_text(encoding="utf-8").startswith("tree:") or "\ntree:" in path.read_text(
            encoding="utf-8"
        ):
            found.append(path)
    return found


def test_there_are_example_missions():
    assert len(mission_files()) >= 2


@pytest.mark.parametrize("path", mission_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_mission_in_the_repository_validates(path, registry):
    _, issues = validate_mission(path, registry)
    assert [str(i) for i in issues] == []


def test_unknown_node_type_suggests_the_close_name(tmp_path, registry):
    found = issues_of(tmp_path, "tree:\n  sequence:\n    - wiat: {seconds: 1}\n", registry)
    assert found == ["3:7: unknown node type 'wiat' (did you mean 'wait'?)"]


def test_unknown_parameter_suggests_and_lists_parameters(tmp_path, registry):
    found = issues_of(tmp_path, "tree:\n  wait: {secnds: 1}\n", registry)
    assert len(found) == 2
    assert found[0].startswith("2:3: wait: missing parameter 'seconds'")
    assert found[1] == (
        "2:18: wait: unknown parameter 'secnds' (did you mean 'seconds'?); it takes: name, seconds"
    )


def test_parameter_type_range_and_choices(tmp_path, registry):
    text = """
    tree:
      sequence:
        - wait: {seconds: soon}
        - wait: {seconds: -1}
        - retry: {attempts: 0, child: succeed}
        - for_each: {items: xs, as: x, on_failure: ignore, child: succeed}
        - sequence: {memory: "yes", children: [succeed]}
    blackboard: {xs: []}
    """
    found = issues_of(tmp_path, text, registry)
    assert found == [
        "3:23: wait: parameter 'seconds': expected a number, got str 'soon'",
        "4:23: wait: parameter 'seconds': must be >= 0.0 s, got -1.0 s",
        "5:25: retry: parameter 'attempts': must be >= 1, got 0",
        "6:48: for_each: parameter 'on_failure': must be one of 'stop', 'skip', got 'ignore'",
        "7:26: sequence: parameter 'memory': expected true or false, got str 'yes'",
    ]


def test_unknown_section_and_core_field_errors(tmp_path, registry):
    text = """
    robott: rbe3001
    device: simulator
    rate_hz: 0
    timeout_s: forever
    tree: succeed
    """
    found = issues_of(tmp_path, text, registry)
    assert found == [
        "1:9: unknown section 'robott' (did you mean 'robot'?)",
        "2:9: device: must be one of sim, mock, hid, got 'simulator'",
        "3:10: rate_hz: must be >= 1 and <= 1000 Hz, got 0",
        "4:12: timeout_s: expected a finite number, got 'forever'",
    ]


def test_missing_tree_and_bad_robot(tmp_path, registry):
    found = issues_of(tmp_path, "robot: no_such_arm\nname: x\n", registry)
    assert found[0].startswith("1:1: missing section 'tree'")
    assert found[1].startswith("1:8: robot: unknown built-in robot 'no_such_arm'")


def test_yaml_syntax_error_has_its_position(tmp_path, registry):
    found = issues_of(tmp_path, "tree:\n  sequence: [a, b\n", registry)
    assert len(found) == 1 and found[0].startswith("3:1: YAML syntax:")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "",
            "1:1: a mission file is a mapping of sections (robot:, tree:, ...), got an empty file",
        ),
        ("- a\n", "1:1: a mission file is a mapping of sections (robot:, tree:, ...), got a list"),
        ("tree: {wait: {seconds: 1}, name: x}\n", "1:7: a node is one key, its type, with the"),
        ("tree: 3\n", "1:7: a node is a type name or {type: parameters}, got int 3"),
        ("tree: {sequence: []}\n", "1:18: sequence: children must be a list of at least one node"),
        ("tree: {inverter: {}}\n", "1:7: inverter: a decorator needs exactly one 'child'"),
        ("tree: {wait: 3}\n", "1:14: wait: expected its parameters as a mapping, got int 3"),
        ("a: &x [*x]\ntree: succeed\n", "1:4: YAML syntax: a[0]: an alias refers to itself"),
    ],
)
def test_structural_errors(tmp_path, registry, text, expected):
    found = issues_of(tmp_path, text, registry)
    assert found and found[0].startswith(expected), found


def test_data_flow_reads_need_an_earlier_writer(tmp_path, registry):
    text = """
    blackboard: {ready: true}
    tree:
      sequence:
        - check: {key: ready}
        - check: {key: holding}
        - set: {key: holding, value: true}
        - check: {key: holdng}
        - parallel:
            - set: {key: left, value: 1}
            - check: {key: left}
    """
    found = issues_of(tmp_path, text, registry)
    assert len(found) == 3
    assert found[0].startswith("5:7: check 'check' reads blackboard key 'holding', which nothing")
    assert found[1].startswith("7:7: check 'check' reads blackboard key 'holdng'")
    assert "(did you mean 'holding'?)" in found[1]
    assert found[2].startswith("10:11: check 'check' reads blackboard key 'left'")


def test_for_each_item_is_available_to_its_child_and_subtrees(tmp_path, registry):
    text = """
    blackboard: {xs: [1, 2]}
    subtrees:
      use: {check: {key: x, op: ">", value: 0}}
    tree:
      for_each: {items: xs, as: x, child: {subtree: use}}
    """
    assert issues_of(tmp_path, text, registry) == []


def test_subtree_errors(tmp_path, registry):
    text = """
    subtrees:
      loop: {sequence: [succeed, {subtree: loop}]}
      pick: succeed
    tree:
      sequence:
        - subtree: pik
        - pick
        - subtree: loop
    """
    found = issues_of(tmp_path, text, registry)
    assert "2:30: subtree recursion: loop -> loop" in found
    assert "6:7: unknown subtree 'pik' (did you mean 'pick'?); defined: loop, pick" in found
    assert "7:7: unknown node type 'pick' ('pick' is a subtree: write {subtree: pick})" in found


def test_include_makes_subtrees_available_and_detects_cycles(tmp_path, registry):
    write(tmp_path, "lib/a.yaml", "include: b.yaml\nsubtrees:\n  from_a: succeed\n")
    write(tmp_path, "lib/b.yaml", "include: a.yaml\nsubtrees:\n  from_b: succeed\n")
    text = """
    include: [lib/a.yaml, lib/missing.yaml]
    tree: {sequence: [{subtree: from_a}, {subtree: from_b}]}
    """
    found = issues_of(tmp_path, text, registry)
    assert len(found) == 2
    assert any(f.startswith("1:23: include: no such file") for f in found)
    cycle = [i for i in validate_mission(tmp_path / "m.yaml", registry)[1] if "cycle" in i.message]
    assert cycle[0].file.endswith("b.yaml") and cycle[0].line == 1 and cycle[0].column == 10
    assert cycle[0].message == "include cycle: m.yaml -> a.yaml -> b.yaml -> a.yaml"


def test_duplicate_subtree_across_files(tmp_path, registry):
    write(tmp_path, "lib.yaml", "subtrees:\n  pick: succeed\n")
    found = issues_of(
        tmp_path, "include: lib.yaml\nsubtrees:\n  pick: fail\ntree: succeed\n", registry
    )
    assert len(found) == 1 and "subtree 'pick' is already defined at" in found[0]


def test_parallel_selected_names_must_be_children(tmp_path, registry):
    text = """
    tree:
      parallel:
        policy: success_on_selected
        selected: [a, c]
        children:
          - succeed: {name: a}
          - succeed: {name: b}
    """
    assert issues_of(tmp_path, text, registry) == [
        "4:19: parallel 'parallel': no child named 'c' (children: a, b)"
    ]


def test_all_errors_are_reported_at_once_in_file_order(tmp_path, registry):
    text = """
    tree:
      sequence:
        - wiat: {seconds: 1}
        - wait: {seconds: x}
        - grab
    colour: red
    """
    path = write(tmp_path, "m.yaml", text)
    _, issues = validate_mission(path, registry)
    assert [(i.line, i.column) for i in issues] == [(3, 7), (4, 23), (5, 7), (6, 9)]
    assert all(str(i).startswith(f"{path}:") for i in issues)


def test_plugin_folder_that_fails_to_import_is_an_error_not_a_crash(tmp_path, registry):
    write(tmp_path, "plugins/broken.py", "raise RuntimeError('boom')\n")
    found = issues_of(tmp_path, "plugins: [plugins, nowhere]\ntree: succeed\n", registry)
    assert found[0].startswith("1:11: plugin '") and "RuntimeError: boom" in found[0]
    assert found[1].startswith("1:20: plugins: no such folder")


def test_world_path_is_checked_and_resolved(tmp_path, registry):
    write(tmp_path, "worlds/w.yaml", EMPTY_WORLD)
    mission, issues = validate_mission(
        write(tmp_path, "m.yaml", "world: worlds/w.yaml\ncamera: cams/c.yaml\ntree: succeed\n"),
        registry,
    )
    assert [f"{i.line}:{i.column}" for i in issues] == ["2:9"]
    assert mission.world == str((tmp_path / "worlds/w.yaml").resolve())


def test_world_override_replaces_the_missions_world(tmp_path, registry):
    other = write(tmp_path, "elsewhere/w2.yaml", EMPTY_WORLD)
    path = write(tmp_path, "m.yaml", "world: missing.yaml\ntree: succeed\n")
    mission, issues = validate_mission(path, registry, world=other)
    assert issues == [] and mission.world == str(other.resolve())
