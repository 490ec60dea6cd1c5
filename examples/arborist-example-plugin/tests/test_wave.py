"""The `wave` node, tested at tree level with the arborist testing kit.

`arborist_mission` comes from the arborist pytest plugin (installed with arborist); the node
comes from this package's `arborist.plugins` entry point, as a user's mission would find it.
"""

from pathlib import Path

import numpy as np
import pytest
from py_trees.common import Status

from arborist.mission import default_registry

MISSION = Path(__file__).resolve().parents[1] / "missions" / "wave.yaml"
RUNNING, SUCCESS, FAILURE = Status.RUNNING, Status.SUCCESS, Status.FAILURE


def test_the_node_is_registered_through_the_entry_point():
    node_type = default_registry().get("wave")
    assert node_type is not None, (
        "install the package: pip install examples/arborist-example-plugin"
    )
    assert node_type.plugin.startswith("arborist_example")


def test_waves_both_joints_and_returns_to_the_start_pose(arborist_mission):
    h = arborist_mission(MISSION, device="mock", seed=1)
    start_q = h.robot.status().q.copy()
    h.run_until_done(timeout_s=20)

    h.assert_outcome("success")
    h.assert_visited(["wave base", "wave elbow"])
    h.assert_statuses("wave base", [RUNNING, ..., SUCCESS])
    moves = h.assert_sent("move_joints", count=2 * 2 + 1 + 2 * 1 + 1)
    assert np.allclose(moves[-1].args["q"], start_q)
    assert np.allclose(h.robot.status().q, start_q, atol=0.01)
    assert [e["message"] for e in h.report.log] == ["waved 2 times", "waved 1 time"]


def test_a_stuck_joint_fails_the_wave_with_the_joint_and_the_distance(arborist_mission):
    h = arborist_mission(MISSION, device="mock", seed=1)
    h.device_faults.stuck_joint(0, at_s=0.1)
    h.run_until_done(timeout_s=20)

    h.assert_outcome("failure", reason_contains="joint 0 stalled")
    h.assert_statuses("wave base", [RUNNING, ..., FAILURE])
    h.assert_not_visited("wave elbow")
    h.assert_sent("stop", count=1)  # the engine holds the arm after a failure


def test_losing_the_device_mid_wave_ends_the_run_as_a_device_error(arborist_mission):
    h = arborist_mission(MISSION, device="mock", seed=1)
    h.after("wave elbow", RUNNING, lambda h: h.device_faults.lose_device())
    h.run_until_done(timeout_s=20)

    h.assert_outcome("error", reason_contains="DeviceDisconnected")
    assert h.report.extra["device_error"] is True
    h.assert_statuses("wave base", [RUNNING, ..., SUCCESS])


def test_a_wave_beyond_the_joint_limits_fails_before_moving(arborist_mission, tmp_path):
    mission = tmp_path / "too_far.yaml"
    mission.write_text(
        "name: too-far\ndevice: mock\ntree:\n  wave: {joint: 0, amplitude_rad: 2.0}\n"
    )
    h = arborist_mission(mission)
    h.run_until_done(timeout_s=5)

    h.assert_outcome("failure", reason_contains="outside its limits")
    h.assert_not_sent("move_joints")


def test_the_wave_runs_on_the_firmware_simulator(arborist_mission):
    pytest.importorskip("arborist._firmware")
    h = arborist_mission(MISSION, device="sim", seed=2)
    h.run_until_done(timeout_s=30)

    h.assert_outcome("success")
    h.assert_visited(["wave base", "wave elbow"])
