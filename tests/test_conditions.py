"""Conditions (skip_if, success_if, failure_if, while) and post-actions (on_success, on_failure,
on_halted) on any node: checked at load time with file:line:col, acted on at run time."""

from __future__ import annotations

import textwrap
from pathlib import Path

import py_trees
from py_trees.common import Access, Status

from arborist.mission import MissionRun, run_mission, validate_mission


def mission_file(tmp_path: Path, tree: str, blackboard: str = "{}", device: str = "mock") -> Path:
    path = tmp_path / "m.yaml"
    body = textwrap.indent(textwrap.dedent(tree).strip(), "  ")
    path.write_text(f"name: m\ndevice: {device}\nblackboard: {blackboard}\ntree:\n{body}\n")
    return path


def run(tmp_path, tree, blackboard="{}"):
    result = run_mission(mission_file(tmp_path, tree, blackboard), report_path=tmp_path / "r.json")
    assert result.issues == [], [str(i) for i in result.issues]
    return result


def ticks_of(result, name):
    (row,) = [r for r in result.report.node_status_counts if r["name"] == name]
    return row["ticks"]


def messages(result):
    return [entry["message"] for entry in result.report.log]


def test_pre_conditions_decide_without_running_the_node(tmp_path):
    result = run(
        tmp_path,
        """
        sequence:
          - log: {name: Skipped, message: not logged, skip_if: "colour == 'red'"}
          - log: {name: Done, message: not logged either, success_if: "count >= 3"}
          - log: {name: Runs, message: logged, skip_if: "colour == 'blue'"}
        """,
        "{colour: red, count: 3}",
    )
    assert result.outcome == "success"
    assert messages(result) == ["logged"]
    assert ticks_of(result, "Skipped") == {"SUCCESS": 1}


def test_failure_if_fails_with_the_code_condition_which_recover_can_route(tmp_path):
    failed = run(tmp_path, 'log: {message: x, failure_if: "count > 2"}', "{count: 3}")
    assert failed.outcome == "failure" and "failure: count > 2" in failed.reason
    recovered = run(
        tmp_path,
        """
        recover:
          on: {condition: skip}
          child: {log: {message: x, failure_if: "count > 2"}}
        """,
        "{count: 3}",
    )
    assert recovered.outcome == "success" and messages(recovered) == []


def test_post_actions_write_the_blackboard_after_the_node(tmp_path):
    result = run(
        tmp_path,
        """
        sequence:
          - for_each:
              items: items
              as: item
              child:
                selector:
                  - check: {key: item, op: ">", value: 1, on_success: {big: "big + 1"},
                            on_failure: {small: "small + [item]"}}
                  - succeed
          - check: {key: big, value: 2}
          - check: {key: small, value: [1]}
        """,
        "{items: [1, 2, 3], big: 0, small: []}",
    )
    assert result.outcome == "success", result.reason


def test_while_halts_a_running_node_and_on_halted_runs(tmp_path):
    path = mission_file(
        tmp_path,
        """
        sequence:
          - selector:
              memory: true
              children:
                - home: {name: Mover, pose_deg: [70.0, 20.0, 60.0], while: "go",
                         on_halted: {halted: "true"}}
                - check: {key: halted}
          - check: {key: halted}
        """,
        "{go: true, halted: false}",
    )
    mission, issues = validate_mission(path)
    assert issues == []
    with MissionRun(mission, device="mock") as run:
        run.start()
        for _ in range(5):
            assert run.tick() == Status.RUNNING
            run.robot.sleep(run.period_s)
        client = py_trees.blackboard.Client(name="test")
        client.register_key(key="go", access=Access.WRITE)
        client.register_key(key="halted", access=Access.READ)
        client.set("go", False)
        assert run.tick() == Status.SUCCESS
        mover = next(n for n in run.runner.root.iterate() if n.name == "Mover")
        assert mover.status == Status.FAILURE and mover.failure_code == "condition"
        assert run.robot.commands[-1].name == "stop"  # the halt held the arm
        assert client.get("halted") is True
        run.finish("success", "")


def test_a_condition_on_a_missing_field_fails_the_node_and_says_why(tmp_path):
    result = run(tmp_path, 'log: {message: x, skip_if: "target.colour == 1"}', "{target: {}}")
    assert result.outcome == "failure"
    assert "condition: no field 'colour' (it has: none)" in result.reason


def test_misuse_is_reported_at_the_expression(tmp_path):
    path = mission_file(
        tmp_path,
        """
        sequence:
          - log: {message: a, skip_if: "count >"}
          - log: {message: b, skip_if: "count + 1"}
          - log: {message: c, failure_if: "name < 3"}
          - log: {message: d, skip_if: "target.go()"}
          - log: {message: e, on_success: [1]}
          - log: {message: f, while: "ghost == 1"}
          - log: {message: g, on_failure: {bad-key: "1"}}
        """,
        "{count: 0, name: red, target: {}}",
    )
    found = {(i.line, i.column): i.message for i in validate_mission(path)[1]}
    assert found[(6, 35)].startswith("skip_if: syntax")
    assert found[(7, 34)] == "skip_if: must be true or false, but 'count + 1' is an int"
    assert found[(8, 45)] == "failure_if: cannot compare str < int"
    assert found[(9, 35)] == "skip_if: calls are not allowed"
    assert found[(10, 37)].startswith("on_success: expected a mapping of blackboard key")
    assert "reads blackboard key 'ghost', which nothing before it writes" in found[(11, 7)]
    assert found[(12, 47)] == "on_failure: 'bad-key' is not a blackboard key name"


def test_a_node_types_own_parameter_of_that_name_wins(tmp_path):
    """for_each has an on_failure parameter (stop/skip): it stays the parameter."""
    path = mission_file(
        tmp_path,
        "for_each: {items: items, as: it, on_failure: skip, child: succeed}",
        "{items: []}",
    )
    assert validate_mission(path)[1] == []


def test_the_reference_examples_validate(tmp_path):
    import re

    reference = (Path(__file__).resolve().parents[1] / "docs" / "mission-reference.md").read_text()
    blocks = re.findall(r"```yaml\n(.*?)```", reference, re.DOTALL)
    for heading in ("tree:\n  sequence:\n    - log: {message: red one", "subtrees:\n  count_up:"):
        (block,) = [b for b in blocks if heading in b]  # whole missions, their blackboard too
        path = tmp_path / "example.yaml"
        path.write_text("name: example\ndevice: mock\n" + block)
        assert [str(i) for i in validate_mission(path)[1]] == []
