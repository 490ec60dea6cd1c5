"""Actuators are owned: a resource has one commander at a time, checked at load and at run time."""

from __future__ import annotations

import textwrap
from pathlib import Path

import py_trees
import pytest
from arborist.behaviours import Node, Status
from arborist.plugins.home import Home

from arborist.cli import main
from arborist.mission import Context, Mission, RunReport, validate_mission
from arborist.mission.registry import PluginError, builtin_registry


def mission_file(tmp_path: Path, tree: str, extra: str = "") -> Path:
    path = tmp_path / "m.yaml"
    body = textwrap.indent(textwrap.dedent(tree).strip(), "  ")
    path.write_text(f"name: m\ndevice: mock\n{extra}tree:\n{body}\n")
    return path


def test_a_parallel_of_two_motion_nodes_is_rejected_with_both_places(tmp_path, capsys):
    path = mission_file(
        tmp_path,
        """
        parallel:
          children:
            - home
            - sequence: [{wait: {seconds: 1.0}}, {home: {name: Again}}]
        """,
    )
    _, issues = validate_mission(path)
    (issue,) = issues
    assert (issue.line, issue.column) == (4, 3)
    assert "branches 1 and 2 can both command the arm" in issue.message
    assert f"home 'home' at {path}:6:9" in issue.message
    assert f"home 'Again' at {path}:7:44" in issue.message
    assert main(["validate", str(path)]) == 2
    assert f"{path}:4:3: parallel 'parallel': branches 1 and 2" in capsys.readouterr().err


def test_the_check_follows_subtrees_and_allows_different_resources(tmp_path):
    subtrees = "subtrees:\n  pick: {sequence: [approach, grasp]}\n"
    clash = mission_file(
        tmp_path,
        "parallel: [{subtree: pick}, {grasp: {name: Squeeze}}]",
        "blackboard: {target: {id: a, position_m: [0.1, 0.0, 0.0]}}\n" + subtrees,
    )
    (issue,) = validate_mission(clash)[1]  # one error for the pair, naming what they share
    assert "can both command the arm and the gripper: approach 'approach'" in issue.message
    fine = mission_file(tmp_path, "parallel: [home, {wait: {seconds: 1.0}}, {log: {message: hi}}]")
    assert validate_mission(fine)[1] == []


@pytest.fixture
def context(tmp_path):
    from arborist.drivers import connect

    robot = connect("mock")
    py_trees.blackboard.Blackboard.clear()
    mission = Mission(path=tmp_path / "m.yaml", name="m", robot=robot.description)
    yield Context(
        mission=mission,
        description=robot.description,
        report=RunReport("m", "mock", 0, robot.now),
        robot=robot,
    )
    robot.close()


def test_a_second_claimant_fails_naming_the_holder_and_gets_it_once_released(context):
    first = Home("First", params={"pose_deg": [30.0, 20.0, 40.0]}, context=context)
    second = Home("Second", context=context)
    first.arborist_mark = "m.yaml:3:5"
    first.tick_once()
    second.tick_once()
    assert first.status == Status.RUNNING and second.status == Status.FAILURE
    assert second.failure_code == "resource_busy"
    assert second.feedback_message == "resource 'arm' is held by home 'First' at m.yaml:3:5"
    assert context.owners.held() == {"arm": "home 'First' at m.yaml:3:5"}
    first.stop(Status.INVALID)  # a halt releases it (and holds the arm)
    assert context.owners.held() == {}
    assert context.robot.commands[-1].name == "stop"
    second.tick_once()
    assert second.status == Status.RUNNING
    assert context.owners.holder("arm") is second


def test_in_a_parallel_built_without_validation_the_second_branch_fails(context):
    """The engine enforces ownership even when a tree never went through the loader."""
    first, second = Home("First", context=context), Home("Second", context=context)
    policy = py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=True)
    root = py_trees.composites.Parallel("both", policy, [first, second])
    root.tick_once()
    assert root.status == Status.FAILURE
    assert second.feedback_message == "resource 'arm' is held by home 'First'"
    assert first.status == Status.INVALID and context.owners.held() == {}


def test_a_node_releases_its_resources_when_it_finishes(context):
    node = Home("Only", params={"pose_deg": [0.0, 45.0, 0.0]}, context=context)
    for _ in range(500):
        node.tick_once()
        if node.status != Status.RUNNING:
            break
        context.robot.sleep(0.01)
    assert node.status == Status.SUCCESS
    assert context.owners.held() == {}


def test_resource_declarations_are_checked_when_registered():
    class Bad(Node):
        """Commands something oddly named."""

        type_name = "bad"
        resources = ("Arm!",)

        def update(self) -> Status:
            return Status.SUCCESS

    with pytest.raises(PluginError, match=r"resources: 'Arm!' is not a resource name"):
        builtin_registry().register_node(Bad, "test")
