"""Subtree scopes: a long-form call has its own blackboard keys, ports remapped at the call;
the data-flow check follows keys across the boundary and names both places."""

from __future__ import annotations

import textwrap
from pathlib import Path

from arborist.mission import run_mission, validate_mission

COUNTER = """
subtrees:
  count_up:
    sequence:
      - set: {key: step, value: 1}
      - log: {message: counted, on_success: {total: "total + step"}}
"""


def mission_file(tmp_path: Path, tree: str, blackboard: str = "{}", subtrees: str = "") -> Path:
    path = tmp_path / "m.yaml"
    body = textwrap.indent(textwrap.dedent(tree).strip(), "  ")
    path.write_text(
        f"name: m\ndevice: mock\nblackboard: {blackboard}\n{textwrap.dedent(subtrees)}"
        f"tree:\n{body}\n"
    )
    return path


def outcome(tmp_path, tree, blackboard="{}", subtrees=COUNTER):
    path = mission_file(tmp_path, tree, blackboard, subtrees)
    result = run_mission(path, report_path=tmp_path / "r.json")
    assert result.issues == [], [str(i) for i in result.issues]
    return result


def test_ports_connect_the_subtrees_keys_to_the_callers(tmp_path):
    result = outcome(
        tmp_path,
        """
        sequence:
          - subtree: {name: count_up, ports: {total: apples}}
          - subtree: {name: count_up, ports: {total: apples}}
          - subtree: {name: count_up, ports: {total: pears}}
          - check: {key: apples, value: 2}
          - check: {key: pears, value: 1}
        """,
        "{apples: 0, pears: 0}",
    )
    assert result.outcome == "success", result.reason


def test_a_scoped_calls_own_keys_do_not_reach_the_caller(tmp_path):
    path = mission_file(
        tmp_path,
        """
        sequence:
          - subtree: {name: count_up, ports: {total: apples}}
          - check: {key: step, value: 1}
        """,
        "{apples: 0}",
        COUNTER,
    )
    (issue,) = validate_mission(path)[1]
    assert (issue.line, issue.column) == (13, 7)
    assert "reads blackboard key 'step', which nothing before it writes" in issue.message
    assert "written before it: apples, total" not in issue.message


def test_the_short_form_and_auto_remap_share_the_callers_keys(tmp_path):
    result = outcome(
        tmp_path,
        """
        sequence:
          - subtree: count_up
          - subtree: {name: count_up, auto_remap: true}
          - check: {key: total, value: 2}
          - check: {key: step, value: 1}
        """,
        "{total: 0}",
    )
    assert result.outcome == "success", result.reason


def test_a_key_read_inside_that_nothing_writes_names_the_call(tmp_path):
    path = mission_file(
        tmp_path,
        "subtree: {name: count_up, ports: {totl: total}}",
        "{total: 0}",
        COUNTER,
    )
    found = {(i.line, i.column): i.message for i in validate_mission(path)[1]}
    inside = found[(9, 9)]
    assert "reads blackboard key 'total', which nothing before it writes" in inside
    assert f"in subtree count_up, called at {path}:11:3" in inside
    assert "map it at the call with ports: {total: ...}" in inside
    unused = found[(11, 43)]
    assert f"subtree 'count_up' (defined at {path}:7:5) uses no blackboard key 'totl'" in unused
    assert "(did you mean 'total'?)" in unused


def test_a_private_key_written_and_never_read_names_both_places(tmp_path):
    subtrees = """
    subtrees:
      measure:
        sequence:
          - set: {key: reading, value: 3}
          - set: {key: result, value: 1}
    """
    path = mission_file(
        tmp_path,
        """
        sequence:
          - subtree: {name: measure, ports: {result: result}}
          - check: {key: result, value: 1}
        """,
        "{}",
        subtrees,
    )
    (issue,) = validate_mission(path)[1]
    assert (issue.line, issue.column) == (8, 9)
    assert "set 'set' writes blackboard key 'reading', which nothing reads" in issue.message
    assert f"in subtree measure, called at {path}:12:7" in issue.message


def test_a_loop_variable_inside_a_scoped_subtree_stays_inside(tmp_path):
    subtrees = """
    subtrees:
      visit:
        for_each: {items: things, as: thing, child: {log: {message: "x", skip_if: "thing == 2"}}}
    """
    ok = mission_file(
        tmp_path, "subtree: {name: visit, ports: {things: items}}", "{items: [1, 2]}", subtrees
    )
    assert validate_mission(ok)[1] == []
    leaky = mission_file(
        tmp_path,
        "sequence: [{subtree: {name: visit, ports: {things: items}}}, {exists: {key: thing}}]",
        "{items: [1, 2]}",
        subtrees,
    )
    (issue,) = validate_mission(leaky)[1]
    assert "reads blackboard key 'thing'" in issue.message


def test_call_syntax_errors(tmp_path):
    path = mission_file(
        tmp_path,
        """
        sequence:
          - subtree: {name: count_up, ports: [total], colour: red}
          - subtree: {ports: {total: x}}
          - subtree: {name: count_up, auto_remap: yes please, ports: {total: 3}}
        """,
        "{total: 0}",
        COUNTER,
    )
    found = [str(i) for i in validate_mission(path)[1]]
    assert any("unknown parameter 'colour'" in m for m in found)
    assert any("ports: expected a mapping" in m for m in found)
    assert any("subtree: needs 'name'" in m for m in found)
    assert any("auto_remap: true or false" in m for m in found)
    assert any("ports: total: expected a key name, got 3" in m for m in found)
