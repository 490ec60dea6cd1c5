"""`recover:` routes a failure by its reason code; the codes are checked when the mission loads."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from arborist.mission import run_mission, validate_mission


def mission_file(tmp_path: Path, tree: str, extra: str = "") -> Path:
    path = tmp_path / "m.yaml"
    body = textwrap.indent(textwrap.dedent(tree).strip(), "  ")
    path.write_text(f"name: m\ndevice: mock\n{extra}tree:\n{body}\n")
    return path


def ticks_of(result, name: str) -> dict[str, int]:
    (row,) = [r for r in result.report.node_status_counts if r["name"] == name]
    return row["ticks"]


def run(tmp_path, tree, extra=""):
    return run_mission(mission_file(tmp_path, tree, extra), report_path=tmp_path / "r.json")


def test_a_retried_code_runs_the_child_again_then_gives_up(tmp_path):
    result = run(
        tmp_path,
        """
        recover:
          on: {grasp_missed: retry(2)}
          child: {fail: {name: Grasp, code: grasp_missed, reason: missed}}
        """,
    )
    assert result.outcome == "failure"
    assert ticks_of(result, "Grasp") == {"FAILURE": 3}
    assert "fail 'Grasp'" in result.reason and "missed" in result.reason


def test_attempts_bound_the_tries_across_codes(tmp_path):
    result = run(
        tmp_path,
        """
        recover:
          attempts: 2
          on: {grasp_missed: retry(5)}
          child: {fail: {name: Grasp, code: grasp_missed}}
        """,
    )
    assert ticks_of(result, "Grasp") == {"FAILURE": 2}


def test_skip_succeeds_and_a_handler_node_decides_the_outcome(tmp_path):
    skipped = run(
        tmp_path,
        "recover: {on: {unreachable: skip}, child: {fail: {code: unreachable}}}",
    )
    assert skipped.outcome == "success"
    handled = run(
        tmp_path,
        """
        recover:
          on: {dropped: {sequence: [{log: {message: looking again}}, {fail: {name: Gone}}]}}
          child: {fail: {code: dropped}}
        """,
    )
    assert handled.outcome == "failure" and "fail 'Gone'" in handled.reason
    assert [e["message"] for e in handled.report.log][:1] == ["looking again"]


def test_a_code_not_listed_fails_at_once_and_the_newest_failure_decides(tmp_path):
    result = run(
        tmp_path,
        """
        recover:
          on: {grasp_missed: retry(3)}
          child:
            selector:
              - {fail: {name: First, code: grasp_missed}}
              - {fail: {name: Other, code: dropped}}
        """,
    )
    assert result.outcome == "failure"
    assert ticks_of(result, "Other") == {"FAILURE": 1}  # dropped is not routed: no retry


def test_the_codes_are_checked_against_what_the_child_can_fail_with(tmp_path):
    path = mission_file(
        tmp_path,
        """
        recover:
          on: {grasp_mised: retry(2), timeout: skip}
          child: {sequence: [locate, grasp]}
        """,
        "blackboard: {target: {id: a, position_m: [0.1, 0.0, 0.0]}}\n",
    )
    issues = validate_mission(path)[1]
    messages = {(i.line, i.column): i.message for i in issues}
    message = messages[(6, 23)]
    assert "its child cannot fail with 'grasp_mised' (did you mean 'grasp_missed'?)" in message
    assert "grasp_missed" in message and "not_found" in message and "resource_busy" in message
    assert "cannot fail with 'timeout'" in messages[(6, 42)]


def test_a_timeout_below_makes_timeout_a_code_it_can_fail_with(tmp_path):
    path = mission_file(
        tmp_path,
        "recover: {on: {timeout: skip}, child: {timeout: {seconds: 1.0, child: home}}}",
    )
    assert validate_mission(path)[1] == []


@pytest.mark.parametrize(
    ("on", "problem"),
    [
        ("{x: retry(0)}", "retry needs at least one more try"),
        ("{x: retry(two)}", "write retry(N)"),
        ("{x: skp}", "unknown action 'skp' (did you mean 'skip'?)"),
        ("{Bad-Code: skip}", "'Bad-Code' is not a reason code"),
        ("[]", "'on' must map reason codes to actions"),
    ],
)
def test_misuse_is_reported_with_its_place(tmp_path, on, problem):
    path = mission_file(tmp_path, f"recover: {{on: {on}, child: {{fail: {{code: x}}}}}}")
    issues = validate_mission(path)[1]
    assert any(problem in i.message and i.line == 4 for i in issues), [str(i) for i in issues]


def test_recover_needs_a_child(tmp_path):
    path = mission_file(tmp_path, "recover: {on: {failed: skip}}")
    (issue,) = validate_mission(path)[1]
    assert "recover: needs a 'child'" in issue.message


def test_the_reference_example_validates(tmp_path):
    reference = (Path(__file__).resolve().parents[1] / "docs" / "mission-reference.md").read_text()
    blocks = re.findall(r"```yaml\n(recover:.*?)```", reference, re.DOTALL)
    (block,) = blocks
    subtrees = (
        "subtrees:\n"
        "  pick: {sequence: [locate, approach, grasp, weigh]}\n"
        "  relocate: {sequence: [locate, approach]}\n"
        "blackboard: {target: {id: a, position_m: [0.1, 0.0, 0.015]}, tare: {}}\n"
    )
    path = tmp_path / "m.yaml"
    path.write_text(f"name: m\ndevice: mock\n{subtrees}tree:\n{textwrap.indent(block, '  ')}")
    assert validate_mission(path)[1] == []


def test_the_schema_knows_recover_conditions_and_subtree_calls():
    import jsonschema

    from arborist.mission import default_registry, mission_schema

    validator = jsonschema.Draft202012Validator(mission_schema(default_registry()))

    def errors(tree):
        return list(validator.iter_errors({"tree": tree}))

    good = {
        "sequence": [
            {"log": {"message": "x", "skip_if": "n > 2", "on_success": {"n": "n + 1"}}},
            {"subtree": {"name": "pick", "ports": {"target": "obj"}, "auto_remap": False}},
            {
                "recover": {
                    "on": {"grasp_missed": "retry(2)", "dropped": {"subtree": "pick"}},
                    "child": "home",
                }
            },
        ]
    }
    assert errors(good) == []
    assert errors({"log": {"message": "x", "skip_iff": "n > 2"}})
    assert errors({"recover": {"on": {"grasp_missed": "retyr(2)"}, "child": "home"}})
    assert errors({"subtree": {"name": "pick", "port": {}}})


def test_a_condition_on_a_subtree_call_adds_the_code_condition(tmp_path):
    path = mission_file(
        tmp_path,
        "recover: {on: {condition: skip}, child: {subtree: {name: s, failure_if: 'n > 1'}}}",
        "blackboard: {n: 2}\nsubtrees:\n  s: succeed\n",
    )
    assert validate_mission(path)[1] == []
    result = run_mission(path, report_path=tmp_path / "r.json")
    assert result.outcome == "success"
