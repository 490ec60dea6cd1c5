"""The world in the arm's hands: grasp contact, carrying, release into bins, scripted faults."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from arborist.drivers import connect
from arborist.kinematics import Arm
from arborist.world import WorldError, world_from_text
from arborist.world.cell import Cell, load_cell_world, parse_faults
from arborist.yamlsource import parse_yaml

WORLD = """\
workspace: {x_m: [0.12, 0.26], y_m: [-0.12, 0.12]}
objects:
  - {name: cube, colour: blue, mass_g: 150, shape: cube, size_m: 0.03, height_m: 0.03,
     position_m: [0.18, 0.02]}
bins:
  - {name: bin-a, position_m: [0.14, 0.19], size_m: [0.06, 0.06]}
"""
ARM = Arm.default()
MAX_OPENING_M = 0.05
UP_5CM = np.array([0.0, 0.0, 0.05])


def make_cell(faults_yaml: str = ""):
    robot = connect("mock", motion="instant", noise=False)
    text = WORLD + faults_yaml
    data, locations = parse_yaml(text, "w.yaml")
    world = world_from_text(WORLD, "w.yaml")
    faults = parse_faults(data.get("faults"), locations, world)
    cell = Cell(world, robot, ARM, max_opening_m=MAX_OPENING_M, faults=faults)
    return robot, world, cell


def go(robot, cell, point_m, seconds=0.05):
    robot.move_joints(ARM.ik(np.asarray(point_m, dtype=float)))
    run(robot, cell, seconds)


def run(robot, cell, seconds):
    for _ in range(max(1, round(seconds / 0.01))):
        robot.sleep(0.01)
        cell.update()


def close(robot, cell):
    robot.close_gripper()
    run(robot, cell, 0.4)


def test_closing_on_an_object_holds_it_and_makes_it_the_payload():
    robot, world, cell = make_cell()
    obj = world.object("cube")
    go(robot, cell, obj.grasp_point_m)
    close(robot, cell)
    assert cell.held is obj and obj.held and obj.state == "held"
    assert robot.plant.payload_kg == pytest.approx(0.150)
    assert cell.jaw_opening(0.0) == pytest.approx(0.03 / MAX_OPENING_M)
    assert obj not in world.visible_objects()


def test_a_held_object_is_carried_and_released_into_the_bin_below():
    robot, world, cell = make_cell()
    obj = world.object("cube")
    go(robot, cell, obj.grasp_point_m)
    close(robot, cell)
    go(robot, cell, [0.14, 0.19, 0.06])
    assert np.allclose(obj.position_m, [0.14, 0.19], atol=1e-3)
    robot.open_gripper()
    run(robot, cell, 0.4)
    assert cell.held is None and obj.state == "in_bin" and obj.bin == "bin-a"
    assert robot.plant.payload_kg == 0.0
    assert [e.kind for e in cell.events] == ["grasped", "released"]


def test_released_over_the_table_it_is_dropped_there():
    robot, world, cell = make_cell()
    obj = world.object("cube")
    go(robot, cell, obj.grasp_point_m)
    close(robot, cell)
    go(robot, cell, [0.22, -0.05, 0.06])
    robot.open_gripper()
    run(robot, cell, 0.4)
    assert obj.state == "dropped" and obj.bin is None
    assert np.allclose(obj.position_m, [0.22, -0.05], atol=1e-3)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 0.025), st.floats(0.0, 2 * np.pi))
def test_the_jaw_catches_the_object_only_within_its_slack(offset_m, angle):
    slack_m = (MAX_OPENING_M - 0.03) / 2
    assume(abs(offset_m - slack_m) > 5e-4)
    robot, world, cell = make_cell()
    obj = world.object("cube")
    tool = obj.grasp_point_m + offset_m * np.array([np.cos(angle), np.sin(angle), 0.0])
    go(robot, cell, tool)
    close(robot, cell)
    assert (cell.held is obj) == (offset_m <= slack_m)
    assert robot.plant.payload_kg == (0.15 if offset_m <= slack_m else 0.0)


def test_a_slip_fault_drops_the_object_once_it_is_lifted():
    robot, world, cell = make_cell("faults:\n  - {object: cube, kind: slip, height_m: 0.02}\n")
    obj = world.object("cube")
    go(robot, cell, obj.grasp_point_m)
    close(robot, cell)
    assert cell.held is obj
    go(robot, cell, obj.grasp_point_m + UP_5CM)
    assert cell.held is None and obj.state == "dropped"
    assert robot.plant.payload_kg == 0.0 and cell.jaw_opening(0.0) == 0.0
    go(robot, cell, obj.grasp_point_m)  # fires once only: a second grasp holds
    robot.open_gripper()
    run(robot, cell, 0.4)
    close(robot, cell)
    go(robot, cell, obj.grasp_point_m + UP_5CM)
    assert cell.held is obj


def test_a_nudge_moves_the_object_as_the_arm_comes_down_on_it():
    robot, world, cell = make_cell(
        "faults:\n  - {object: cube, kind: nudge, offset_m: [0.03, 0.0], within_m: 0.01}\n"
    )
    obj = world.object("cube")
    go(robot, cell, [0.10, -0.10, 0.02])
    go(robot, cell, obj.grasp_point_m + UP_5CM)  # above it: not yet
    assert np.allclose(obj.position_m, [0.18, 0.02])
    go(robot, cell, obj.grasp_point_m + UP_5CM / 5)
    assert np.allclose(obj.position_m, [0.21, 0.02])
    assert cell.events[-1].kind == "nudge"
    close(robot, cell)
    assert cell.held is None


def test_push_and_remove_faults():
    robot, world, cell = make_cell(
        "faults:\n  - {object: cube, kind: push, to_m: [0.37, 0.0]}\n"
        "  - {object: cube, kind: remove, when: at_time, at_s: 0.5}\n"
    )
    obj = world.object("cube")
    run(robot, cell, 0.02)
    assert np.allclose(obj.position_m, [0.37, 0.0])
    run(robot, cell, 0.6)
    assert obj.state == "removed" and obj not in world.visible_objects()


@pytest.mark.parametrize(
    ("fault", "message"),
    [
        ("{object: cube, kind: melt}", "faults[0].kind: must be one of"),
        ("{object: cube, kind: nudge}", "a nudge fault needs 'offset_m'"),
        ("{object: cube, kind: slip, times: 0}", "faults[0].times: expected a whole number"),
        ("{object: cube, kind: slip, when: later}", "faults[0].when: must be one of"),
        ("{object: cube, kind: push, to_m: [1]}", "faults[0].to_m: expected [x, y]"),
        ("{object: cube, kind: slip, colour: red}", "faults[0].colour: unknown field"),
    ],
)
def test_fault_errors_name_file_line_and_field(tmp_path, fault, message):
    path = tmp_path / "w.yaml"
    path.write_text(WORLD + f"faults:\n  - {fault}\n")
    with pytest.raises(WorldError, match=r"w\.yaml:8:\d+: ") as caught:
        load_cell_world(path)
    assert message in str(caught.value)


def test_a_plain_world_loads_without_faults():
    world, faults = load_cell_world(
        __import__("arborist.world", fromlist=["WORLDS_DIR"]).WORLDS_DIR / "default.yaml", seed=4
    )
    assert len(world.objects) == 6 and faults == []


@settings(max_examples=150, deadline=None)
@given(st.text(max_size=200))
def test_loading_any_text_raises_only_world_errors(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "w.yaml"
    path.write_text(WORLD + "faults:\n" + text, encoding="utf-8")
    try:
        load_cell_world(path)
    except WorldError:
        pass


def test_on_the_sim_the_jaw_stops_on_the_object_but_the_board_reports_only_its_command():
    from arborist.drivers.homing import connect_homed

    robot = connect_homed("sim", seed=2)
    world = world_from_text(WORLD, "w.yaml")
    cell = Cell(world, robot, ARM, max_opening_m=MAX_OPENING_M)
    obj = world.object("cube")
    robot.move_joints(ARM.ik(obj.grasp_point_m))
    run(robot, cell, 1.0)
    close(robot, cell)
    assert cell.held is obj
    width = 0.03 / MAX_OPENING_M
    assert abs(robot.plant.true_state()["gripper_opening"] - width) < 0.02  # the jaw, blocked
    assert robot.status().gripper_opening == 0.0  # no jaw sensor: the last command (closed)
    robot.open_gripper()
    run(robot, cell, 0.4)
    assert cell.held is None and robot.status().gripper_opening == 1.0
    assert robot.plant.true_state()["gripper_opening"] > 0.9
    robot.close()


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan")])
def test_the_sim_refuses_a_jaw_stop_outside_the_opening_range(bad):
    robot = connect("sim", seed=0)
    with pytest.raises(ValueError, match="obstruction"):
        robot.plant.set_gripper_obstruction(bad)
    robot.close()
