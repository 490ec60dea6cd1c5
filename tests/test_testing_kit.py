"""The testing kit (arborist.testing): harness, recorded statuses, scripted faults, assertions,
failure messages and the pytest plugin. Missions here use the generic nodes and two small
folder-plugin nodes that move the arm, so the kit is tested apart from the robot skills."""

from __future__ import annotations

import itertools
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from py_trees.common import Status
from test_mission_support import ROOT, generic_registry, write

from arborist.mission import InvalidMissionError
from arborist.testing import (
    HarnessError,
    MissionAssertionError,
    MissionHarness,
    UnsupportedFaultError,
    as_status,
    collapse,
    matches,
)
from arborist.testing.patterns import first_missing

pytest_plugins = ["pytester"]

RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE
SORT_SHAPED = ROOT / "missions" / "examples" / "sort_shaped.yaml"

NODES = '''
from arborist.behaviours import Node, Param, Status


class Reach(Node):
    """Move to `q_rad`; succeed once every joint is within tolerance, fail after `limit_s`."""

    type_name = "reach"
    q_rad = Param(list[float], unit="rad", doc="target joint angles")
    tolerance_rad = Param(float, 0.01, unit="rad", minimum=0.0)
    limit_s = Param(float, 2.0, unit="s", minimum=0.0)

    def initialise(self) -> None:
        self.context.robot.move_joints(self.q_rad)
        self.started_s = self.context.now()

    def update(self) -> Status:
        q = self.context.robot.status().q
        error = max(abs(a - b) for a, b in zip(q, self.q_rad))
        if error <= self.tolerance_rad:
            return Status.SUCCESS
        if self.context.now() - self.started_s > self.limit_s:
            self.feedback_message = f"still {error:.3f} rad away after {self.limit_s:g} s"
            return Status.FAILURE
        self.feedback_message = f"{error:.3f} rad to go"
        return Status.RUNNING


class CtrlC(Node):
    """Raise KeyboardInterrupt on the `after`th tick, as Ctrl-C at the terminal would."""

    type_name = "ctrl_c"
    after = Param(int, 2, minimum=1)

    def initialise(self) -> None:
        self.ticks = 0

    def update(self) -> Status:
        self.ticks += 1
        if self.ticks >= self.after:
            raise KeyboardInterrupt
        return Status.RUNNING


class Note(Node):
    """Record an object in the run report: seen, then done, or failed with `fail_reason`."""

    type_name = "note"
    object_id = Param(str)
    fail_reason = Param(str, "")

    def update(self) -> Status:
        report = self.context.report
        report.detected(self.object_id, colour="green")
        if self.fail_reason:
            report.failed(self.object_id, self.fail_reason, node=self.name)
        else:
            report.done(self.object_id, bin="bin-green-light")
        return Status.SUCCESS
'''

ARM_MISSION = """
name: arm
device: mock
rate_hz: 50
timeout_s: {timeout_s}
plugins: nodes
tree:
  sequence:
    name: Move about
    children:
      - reach: {{name: out, q_rad: [0.5, 0.6, 0.2]}}
      - note: {{object_id: obj-1}}
      - reach: {{name: back, q_rad: [0.0, 0.785398, 0.0]}}
      - note: {{object_id: obj-2, fail_reason: grasp slipped}}
"""


@pytest.fixture(scope="module")
def registry():
    return generic_registry()


@pytest.fixture
def arm_mission(tmp_path):
    write(tmp_path, "nodes/arm_nodes.py", NODES)
    return write(tmp_path, "arm.yaml", ARM_MISSION.format(timeout_s=30))


@pytest.fixture
def harness(registry, tmp_path):
    made = []

    def make(mission, **options):
        options.setdefault("report_path", tmp_path / f"report-{len(made)}.json")
        h = MissionHarness(mission, registry=registry, **options)
        made.append(h)
        return h

    yield make
    for h in made:
        h.close()


# ---------------------------------------------------------------------- patterns
statuses = st.lists(st.sampled_from([RUNNING, SUCCESS, FAILURE]), max_size=12)


@given(statuses)
def test_a_sequence_matches_itself_and_a_lone_ellipsis(actual):
    assert matches(actual, actual)
    assert matches(actual, [...])


@given(statuses, st.data())
def test_replacing_any_slice_by_an_ellipsis_still_matches(actual, data):
    i = data.draw(st.integers(0, len(actual)))
    j = data.draw(st.integers(i, len(actual)))
    assert matches(actual, [*actual[:i], ..., *actual[j:]])


@given(statuses, statuses)
def test_without_ellipsis_matching_is_equality(actual, pattern):
    assert matches(actual, pattern) == (actual == pattern)


@given(statuses)
def test_collapse_removes_only_consecutive_repeats(actual):
    collapsed = collapse(actual)
    assert all(a != b for a, b in itertools.pairwise(collapsed))
    assert collapse(collapsed) == collapsed
    assert matches(actual, [x for item in collapsed for x in (item, ...)])


@given(
    st.lists(st.sampled_from("abcd"), max_size=10), st.lists(st.sampled_from("abcd"), max_size=4)
)
def test_first_missing_agrees_with_subsequence_matching(actual, wanted):
    pattern = [x for item in wanted for x in (..., item)] + [...]
    assert (first_missing(actual, wanted) is None) == matches(actual, pattern)


def test_status_names_are_accepted_and_typos_refused():
    assert as_status("success") is SUCCESS
    assert as_status(RUNNING) is RUNNING
    with pytest.raises(ValueError, match="not a node status: 'sucess'"):
        as_status("sucess")


# ---------------------------------------------------------------------- ticking
def test_ticks_advance_robot_time_by_the_mission_period(harness):
    h = harness(SORT_SHAPED)
    assert h.tick(5) is RUNNING
    assert h.ticks == 5
    assert h.time_s == pytest.approx(5 / 50)
    h.run_for(0.2)
    assert h.time_s == pytest.approx(0.3)
    assert not h.done and h.outcome == "running"


def test_run_until_done_gives_the_outcome_and_writes_the_report(harness, tmp_path):
    h = harness(SORT_SHAPED, report_path=tmp_path / "sorted.json")
    assert h.run_until_done(timeout_s=10) == "success"
    h.assert_outcome("success")
    saved = json.loads((tmp_path / "sorted.json").read_text())
    assert saved["outcome"] == "success" and saved["ticks"] == h.ticks
    assert [e["message"] for e in saved["log"]] == ["sorting started", *["placed"] * 3]
    assert h.result.exit_code == 0


def test_ticking_an_ended_mission_is_refused(harness):
    h = harness(SORT_SHAPED)
    h.run_until_done(timeout_s=10)
    with pytest.raises(HarnessError, match="already ended \\(success\\)"):
        h.tick()


def test_a_run_that_outlives_the_tests_limit_is_stopped_and_reported(harness):
    h = harness(SORT_SHAPED)
    with pytest.raises(MissionAssertionError) as failure:
        h.run_until_done(timeout_s=0.1)
    message = str(failure.value)
    assert "expected the mission to end within 0.1 s of robot time" in message
    assert "timeout: the test's limit of 0.1 s robot time passed" in message
    assert h.done and h.report.outcome == "timeout"


def test_the_missions_own_timeout_applies(harness, tmp_path, arm_mission):
    mission = write(tmp_path, "slow.yaml", ARM_MISSION.format(timeout_s=0.2))
    h = harness(mission)
    assert h.run_until_done() == "timeout"
    assert "timeout_s = 0.2 s" in h.reason
    h.assert_sent("stop", count=1)


def test_an_invalid_mission_raises_with_every_issue_and_connects_nothing(harness, tmp_path):
    mission = write(tmp_path, "bad.yaml", "name: bad\ntree:\n  wiat: {seconds: 1}\n")
    with pytest.raises(InvalidMissionError, match=r"bad.yaml:3:3: .*'wiat'.*did you mean 'wait'"):
        harness(mission)


# ---------------------------------------------------------------------- statuses, order
def test_statuses_are_recorded_per_tick_for_names_and_types(harness):
    h = harness(SORT_SHAPED)
    h.run_until_done(timeout_s=10)
    grasp = h.statuses("Grasp")
    assert grasp.count(SUCCESS) == 3 and grasp[0] is RUNNING
    assert h.statuses("Grasp", collapse_repeats=True) == [RUNNING, SUCCESS] * 3
    h.assert_statuses("Grasp", [RUNNING, SUCCESS, ..., SUCCESS])
    assert h.statuses("for_each", collapse_repeats=True) == [RUNNING, SUCCESS]
    assert {v.type for v in h.visits("Grasp")} == {"wait"}


def test_visit_order_is_checked_as_a_subsequence(harness):
    h = harness(SORT_SHAPED)
    h.run_until_done(timeout_s=10)
    h.assert_visited(["log", "Approach", "Grasp", "Place", "Approach", "set", "check"])
    assert h.visited()[:5] == [
        "Sort everything",
        "log",
        "for_each",
        "Pick and place",
        "Has a target",
    ]
    with pytest.raises(MissionAssertionError) as failure:
        h.assert_visited(["set", "Grasp"])
    message = str(failure.value)
    assert "expected the nodes to run in the order set -> Grasp" in message
    assert "'Grasp' never started after 'set'" in message
    assert "last 8 node statuses:" in message
    assert "Sort everything [sequence] SUCCESS" in message


def test_status_mismatch_says_what_was_expected_and_what_happened(harness):
    h = harness(SORT_SHAPED)
    h.run_until_done(timeout_s=10)
    with pytest.raises(MissionAssertionError) as failure:
        h.assert_statuses("Grasp", [RUNNING, FAILURE])
    first_line = str(failure.value).splitlines()[0]
    assert first_line == (
        "expected the statuses of 'Grasp' to match [RUNNING, FAILURE], "
        "got [RUNNING, SUCCESS, RUNNING, SUCCESS, RUNNING, SUCCESS]"
    )


def test_an_unknown_node_name_suggests_the_closest(harness):
    h = harness(SORT_SHAPED)
    with pytest.raises(KeyError, match=r"no node named or typed 'Grsp'.*did you mean 'Grasp'"):
        h.statuses("Grsp")
    with pytest.raises(KeyError, match="did you mean 'Place'"):
        h.assert_visited(["Plac"])


def test_failure_outcome_names_the_failed_node(harness):
    h = harness(ROOT / "missions" / "examples" / "fallback.yaml")
    h.run_until_done(timeout_s=10)
    h.assert_outcome("success")
    h.assert_statuses("fail", [FAILURE])
    h.assert_visited(["fail", "parallel", "count", "count", "check"])
    h.assert_statuses("failure_is_success", [SUCCESS])
    assert h.blackboard("visits") == 2
    with pytest.raises(KeyError, match=r"no key 'visitz'.*visits"):
        h.blackboard("visitz")


# ---------------------------------------------------------------------- commands, report
def test_commands_sent_to_the_arm_are_recorded_in_robot_time(harness, arm_mission):
    h = harness(arm_mission)
    h.run_until_done(timeout_s=10)
    h.assert_outcome("success")
    moves = h.assert_sent("move_joints", count=2)
    assert moves[0].args["q"] == pytest.approx((0.5, 0.6, 0.2))
    assert moves[0].time_s == pytest.approx(h.start_s)
    assert moves[1].time_s > moves[0].time_s
    h.assert_not_sent("stop")
    assert np.allclose(h.robot.status().q, [0.0, 0.785398, 0.0], atol=0.01)
    with pytest.raises(MissionAssertionError, match=r"expected exactly 3 'move_joints'.*got 2"):
        h.assert_sent("move_joints", count=3)
    with pytest.raises(MissionAssertionError, match="expected no 'move_joints' command after"):
        h.assert_not_sent("move_joints", after_s=0.1)


def test_report_objects_are_checked_with_their_record_in_the_message(harness, arm_mission):
    h = harness(arm_mission)
    h.run_until_done(timeout_s=10)
    h.assert_object("obj-1", detected={"colour": "green"}, done={"bin": "bin-green-light"})
    h.assert_object("obj-2", failed="slipped")
    with pytest.raises(MissionAssertionError) as failure:
        h.assert_object("obj-1", done={"bin": "bin-blue-heavy"}, failed="slipped")
    message = str(failure.value)
    assert "done.bin is 'bin-green-light', expected 'bin-blue-heavy'" in message
    assert "no failure mentioning 'slipped' (failures: none)" in message
    with pytest.raises(MissionAssertionError, match=r"no object 'obj-3'.*objects: obj-1, obj-2"):
        h.assert_object("obj-3")


# ---------------------------------------------------------------------- scripted faults
def test_a_lost_device_ends_the_run_as_a_device_error(harness, arm_mission):
    h = harness(arm_mission)
    h.device_faults.lose_device(at_s=0.1)
    h.run_until_done(timeout_s=10)
    h.assert_outcome("error", reason_contains="DeviceDisconnected")
    assert h.report.extra["device_error"] is True
    assert "robot.stop(): the device could not be reached" in h.report.errors
    h.assert_statuses("out", [RUNNING])
    h.assert_not_visited("back")
    assert h.result.exit_code == 3


def test_a_stuck_joint_makes_the_node_fail_with_its_reason(harness, arm_mission):
    h = harness(arm_mission)
    h.device_faults.stuck_joint(1, at_s=0.0)
    h.run_until_done(timeout_s=10)
    h.assert_outcome("failure", reason_contains="reach 'out' at ")
    assert "still 0.185 rad away after 2 s" in h.reason
    h.assert_sent("stop", count=1)


def test_a_rejected_command_is_an_error_naming_the_reason(harness, arm_mission):
    h = harness(arm_mission)
    h.after("out", RUNNING, lambda h: h.device_faults.reject_next_command(reason="out_of_limits"))
    h.run_until_done(timeout_s=10)
    h.assert_outcome("error", reason_contains="out_of_limits")
    h.assert_statuses("out", [RUNNING, ..., SUCCESS])
    h.assert_sent("move_joints", count=2)  # the second, from 'back', was refused
    h.assert_not_visited("back")


def test_triggers_fire_once_at_their_robot_time_or_node_status(harness, arm_mission):
    h = harness(arm_mission)
    fired = []
    h.at(0.3, lambda h: fired.append(("at", h.ticks, round(h.time_s, 3))))
    h.after("out", SUCCESS, lambda h: fired.append(("after", h.statuses("out")[-1])))
    h.run_until_done(timeout_s=10)
    assert fired[0] == ("after", SUCCESS)
    assert fired[1][0] == "at" and fired[1][2] == pytest.approx(0.3)
    assert len(fired) == 2
    with pytest.raises(KeyError, match="did you mean 'out'"):
        h.after("ot", SUCCESS, print)


def test_a_timeout_fault_lasting_a_while_is_a_device_error(harness, arm_mission):
    h = harness(arm_mission)
    h.device_faults.device_timeout(at_s=0.2, duration_s=0.5)
    h.run_until_done(timeout_s=10)
    h.assert_outcome("error", reason_contains="DeviceTimeout")


def test_closing_an_unfinished_run_stops_the_arm_and_writes_the_report(harness, arm_mission):
    h = harness(arm_mission)
    h.tick(3)
    h.close()
    assert h.outcome == "interrupted" and "tick 3" in h.reason
    assert h.report.outcome == "interrupted"
    assert [c.name for c in h.commands()] == ["move_joints", "stop"]
    h.close()  # idempotent


def test_ctrl_c_stops_the_arm_writes_the_report_and_reaches_pytest(harness, tmp_path):
    write(tmp_path, "nodes/arm_nodes.py", NODES)
    mission = write(
        tmp_path,
        "ctrl_c.yaml",
        """
        name: ctrl-c
        plugins: nodes
        tree:
          parallel:
            policy: success_on_all
            children:
              - reach: {q_rad: [0.5, 0.6, 0.2]}
              - ctrl_c: {after: 3}
        """,
    )
    h = harness(mission, report_path=tmp_path / "ctrl_c.json")
    with pytest.raises(KeyboardInterrupt):
        h.run_until_done(timeout_s=10)
    assert h.outcome == "interrupted" and h.ticks == 2
    h.assert_sent("stop", count=1)
    assert json.loads((tmp_path / "ctrl_c.json").read_text())["outcome"] == "interrupted"
    h.assert_statuses("ctrl_c", [RUNNING])


def test_trigger_arguments_are_checked(harness, arm_mission):
    h = harness(arm_mission)
    with pytest.raises(ValueError, match="at: t_s must be a finite time >= 0 s"):
        h.at(float("inf"), print)
    with pytest.raises(ValueError, match="after: nth must be a whole number >= 1"):
        h.after("out", SUCCESS, print, nth=0)


def test_faults_needing_the_mock_are_refused_on_the_sim(harness, arm_mission):
    h = harness(arm_mission, device="sim")
    with pytest.raises(UnsupportedFaultError, match="'stuck_joint' needs the mock device"):
        h.device_faults.stuck_joint(0)
    with pytest.raises(ValueError, match="at_s: expected a finite time >= 0 s"):
        h.device_faults.lose_device(at_s=-1)


def test_a_lost_sim_device_is_injected_between_driver_and_firmware(harness, arm_mission):
    h = harness(arm_mission, device="sim", seed=3)
    h.after("out", SUCCESS, lambda h: h.device_faults.lose_device())
    h.run_until_done(timeout_s=10)
    h.assert_outcome("error", reason_contains="sim device unplugged")
    h.assert_statuses("out", [RUNNING, ..., SUCCESS])
    h.assert_statuses("back", [RUNNING])


# ---------------------------------------------------------------------- the sort mission
SORT = ROOT / "missions" / "sort.yaml"


def record_of(h, world_name):
    """The run report's record of the object the world calls `world_name`."""
    for record in h.report.objects.values():
        if record.get("truth", {}).get("object") == world_name:
            return record
    raise AssertionError(f"no report record for {world_name}: {list(h.report.objects.values())}")


def rules_bin(h, obj):
    """The bin the world's labels give the object's colour and true weight class."""
    heavy = obj.mass_kg * 1000 >= 100
    labels = (obj.colour, "heavy" if heavy else "light")
    return next(b.name for b in h.world.bins if (b.colour, b.weight) == labels)


@pytest.fixture(scope="module")
def sorted_cell(registry, tmp_path_factory):
    """One mock-device run of missions/sort.yaml, shared by the tests that only read it."""
    h = MissionHarness(
        SORT, device="mock", seed=3, registry=registry,
        report_path=tmp_path_factory.mktemp("sort") / "sort.json",
    )  # fmt: skip
    h.run_until_done(timeout_s=240)
    yield h
    h.close()


def test_the_sort_mission_puts_every_object_in_its_bin_on_the_mock(sorted_cell):
    h = sorted_cell
    h.assert_outcome("success")
    h.assert_visited(["home", "tare", "detect", "locate", "approach", "grasp", "weigh", "place"])
    for obj in h.world.objects:
        assert (obj.state, obj.bin) == ("in_bin", rules_bin(h, obj)), obj.name
        h.assert_object(record_of(h, obj.name)["id"], done={"placed": True})
    h.assert_statuses("grasp", [RUNNING, SUCCESS] * len(h.world.objects))
    h.assert_sent("close_gripper", count=len(h.world.objects))
    h.assert_not_sent("stop")


# The sort mission's own cases (default worlds, every failure path, the mock device) are in
# tests/test_sort_mission.py, on the kit; this file checks the kit's mechanics.
FAULTS_WORLD = ROOT / "missions" / "worlds" / "faults" / "all_faults.yaml"


def test_world_faults_scripted_by_the_test_show_in_the_report(registry):
    with MissionHarness(SORT, device="mock", seed=1, registry=registry) as h:
        h.world_script.slip("yellow-light")
        h.world_script.nudge("green-heavy", offset_m=(0.03, 0.0))
        h.world_script.set_mass("blue-light", mass_g=400)
        h.run_until_done(timeout_s=240)

        h.assert_outcome("success")
        slipped = record_of(h, "yellow-light")["id"]
        h.assert_object(slipped, failed="dropped", done={"bin": "bin-yellow-light"})
        h.assert_object(record_of(h, "green-heavy")["id"], failed="grasp missed")
        h.assert_object(record_of(h, "blue-light")["id"], done={"bin": "bin-blue-heavy"})
        assert [e.kind for e in h.world_script.events if e.object == "yellow-light"] == [
            "grasped", "slipped", "grasped", "released",
        ]  # fmt: skip
        assert h.statuses("grasp", collapse_repeats=True).count(FAILURE) == 1
        with pytest.raises(KeyError, match="no object 'purple'"):
            h.world_script.slip("purple")


def test_losing_the_device_while_grasping_ends_the_sort_as_a_device_error(registry):
    with MissionHarness(SORT, device="mock", seed=1, registry=registry) as h:
        h.after("grasp", RUNNING, lambda h: h.device_faults.lose_device())
        h.run_until_done(timeout_s=240)
        h.assert_outcome("error", reason_contains="DeviceDisconnected")
        h.assert_statuses("grasp", [RUNNING])
        h.assert_not_visited("place")
        assert h.report.extra["device_error"] is True


def test_world_faults_work_with_the_firmware_in_the_loop(registry):
    with MissionHarness(SORT, device="sim", seed=1, registry=registry) as h:
        h.world_script.slip("yellow-light")
        h.run_until_done(timeout_s=240)
        h.assert_outcome("success")
        h.assert_object(record_of(h, "yellow-light")["id"], failed="dropped", done={"placed": True})
        assert h.world.object("yellow-light").bin == "bin-yellow-light"
        assert h.report.device == "sim"


def test_a_world_file_given_to_the_harness_replaces_the_missions(registry):
    with MissionHarness(SORT, device="mock", world=FAULTS_WORLD, registry=registry) as h:
        assert h.world.name == "all-faults"
        assert "red-light" in h.world.names()
        with pytest.raises(ValueError, match="offset_m: expected two finite numbers"):
            h.world_script.nudge("red-light", offset_m=(0.01, float("nan")))


def test_a_robot_given_to_the_harness_is_used_and_left_open(registry, arm_mission):
    from arborist.drivers import connect

    with connect("mock", motion="instant") as robot:
        with MissionHarness(arm_mission, robot=robot, registry=registry) as h:
            h.run_until_done(timeout_s=5)
            h.assert_outcome("success")
            assert h.ticks == 1 and h.report.device == "mock"  # instant moves: one tick
        assert robot.status().q == pytest.approx([0.0, 0.785398, 0.0])


def test_an_object_removed_before_detection_is_never_seen(registry):
    with MissionHarness(SORT, device="mock", seed=3, registry=registry) as h:
        h.world_script.remove("blue-heavy", when="now")
        h.run_until_done(timeout_s=240)
        h.assert_outcome("success")
        assert len(h.report.objects) == len(h.world.objects) - 1
        assert "blue-heavy" not in {r["truth"]["object"] for r in h.report.objects.values()}
        h.assert_sent("close_gripper", count=len(h.world.objects) - 1)


def test_world_scripting_refuses_bad_input_and_missions_without_a_world(
    registry, harness, arm_mission
):
    with MissionHarness(SORT, device="mock", seed=3, registry=registry) as h:
        with pytest.raises(ValueError, match="mass_g: expected a finite mass > 0 g"):
            h.world_script.set_mass("blue-light", mass_g=-5)
        with pytest.raises(ValueError, match="when: expected 'approach' or 'now'"):
            h.world_script.remove("blue-light", when="later")
        with pytest.raises(KeyError, match="no object 'blue-lite'"):
            h.world_script.move_object("blue-lite", (0.2, 0.0))
        h.world_script.move_object("blue-light", (0.2, 0.01))
        assert h.world.object("blue-light").position_m.tolist() == [0.2, 0.01]
    h = harness(arm_mission)
    with pytest.raises(LookupError, match="this mission has no simulated world"):
        h.world_script.slip("yellow-light")


# ---------------------------------------------------------------------- pytest plugin
PLUGIN_TEST = """
from py_trees.common import Status
from test_mission_support import generic_registry

MISSION = {mission!r}


def test_passes(arborist_mission, tmp_path):
    h = arborist_mission(MISSION, seed=2, registry=generic_registry())
    h.run_until_done(timeout_s=10)
    h.assert_statuses("Grasp", [Status.RUNNING, ..., Status.SUCCESS])
    assert (tmp_path / "sort_shaped-2-1.json").is_file()


def test_left_running(arborist_mission):
    h = arborist_mission(MISSION, registry=generic_registry())
    h.tick(2)
    test_left_running.harness = h


def test_closed_after_the_test():
    assert test_left_running.harness.outcome == "interrupted"


def test_fails(arborist_mission):
    h = arborist_mission(MISSION, registry=generic_registry())
    h.tick(4)
    assert h.outcome == "success"
"""


def test_the_pytest_plugin_gives_fixtures_and_failure_context(pytester, monkeypatch):
    pytester.makepyfile(test_uses_kit=PLUGIN_TEST.format(mission=str(SORT_SHAPED)))
    monkeypatch.setenv("PYTHONPATH", str(ROOT / "tests"), prepend=os.pathsep)
    result = pytester.runpytest_subprocess(
        "-p", "no:arborist", "-p", "arborist.testing.pytest_plugin", "-p", "no:cacheprovider"
    )
    result.assert_outcomes(passed=3, failed=1)
    result.stdout.fnmatch_lines(
        [
            "*arborist mission 1*",
            "mission 'sort-shaped' * on mock, seed 0: running at tick 4, t=0.080 s",
            "last 8 node statuses:",
        ]
    )


STATE_TEST = """
import os
from pathlib import Path

from arborist.drivers import connect
from arborist.drivers.state import state_dir


def test_simulated_arms_start_uncalibrated_in_a_session_folder(tmp_path_factory):
    assert state_dir().is_relative_to(tmp_path_factory.getbasetemp())
    with connect("sim") as robot:
        assert not robot.status().calibrated


def test_a_subprocess_sees_the_same_folder():
    import subprocess, sys
    code = "from arborist.drivers.state import state_dir; print(state_dir())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout
    assert Path(out.strip()) == state_dir()
"""


def test_the_pytest_plugin_keeps_simulated_arms_out_of_the_users_state(pytester, monkeypatch):
    home = pytester.path / "home"
    monkeypatch.delenv("ARBORIST_STATE_DIR", raising=False)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.delenv("XDG_STATE_HOME", raising=False)
    pytester.makepyfile(test_state=STATE_TEST)
    args = ("-p", "no:arborist", "-p", "arborist.testing.pytest_plugin", "-p", "no:cacheprovider")
    pytester.runpytest_subprocess(*args).assert_outcomes(passed=2)
    assert not (home / ".local" / "state" / "arborist").exists()
    # A folder the user chose is kept.
    chosen = pytester.path / "chosen"
    monkeypatch.setenv("ARBORIST_STATE_DIR", str(chosen))
    pytester.makepyfile(
        test_chosen=f"""
from pathlib import Path
from arborist.drivers.state import state_dir

def test_the_users_folder_is_kept():
    assert state_dir() == Path({str(chosen)!r})
"""
    )
    pytester.runpytest_subprocess(*args, "test_chosen.py").assert_outcomes(passed=1)


def test_the_guides_code_is_the_example_packages_code():
    """Every block the guide marks `<!-- from: path -->` appears verbatim in that file."""
    guide = (ROOT / "docs" / "testing-missions.md").read_text()
    blocks = re.findall(r"<!-- from: (\S+) -->\n```\w+\n(.*?)```", guide, re.DOTALL)
    assert len(blocks) >= 6
    for path, block in blocks:
        assert block in (ROOT / path).read_text(), f"docs/testing-missions.md block from {path}"
    assert "testing-missions.md" in (ROOT / "docs" / "writing-a-plugin.md").read_text()


def test_loading_the_pytest_plugin_does_not_import_the_engine():
    """Every pytest run loads the plugin; it must not slow down suites that never use it."""
    code = "import sys, arborist.testing.pytest_plugin as p; print(*(m in sys.modules for m in "
    code += "('py_trees', 'numpy', 'arborist.mission')))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.split() == ["False", "False", "False"]
    import arborist.testing as kit

    assert all(getattr(kit, name) for name in kit.__all__)
    with pytest.raises(AttributeError, match="no attribute 'Harness'"):
        kit.Harness  # noqa: B018
