"""`arborist calibrate arm | load-cells`, the mission node `calibrate` and runs on uncalibrated
arms, end to end on the simulator and over the fake hidapi module of the driver tests."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from test_drivers_hid import FakeHid

from arborist.cli import main
from arborist.drivers import connect
from arborist.drivers.homing import CalibrationError, calibrate_arm
from arborist.drivers.moves import move_to
from arborist.mission import run_mission
from arborist.robot import builtin_robot_path, load_robot

ROOT = Path(__file__).resolve().parents[1]
SORT = ROOT / "missions" / "sort.yaml"


@pytest.fixture
def fresh_state(tmp_path, monkeypatch):
    """A machine whose simulated arms were never calibrated; the current folder is tmp_path."""
    monkeypatch.setenv("ARBORIST_STATE_DIR", str(tmp_path / "state"))
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def fake_hid(monkeypatch):
    """The fake hidapi module in place of `hid`, one uncalibrated board plugged in."""
    fake = FakeHid(serials=("ARM-A",))
    fake.board.calibrated = False
    monkeypatch.setitem(sys.modules, "hid", fake)
    return fake


def test_calibrate_arm_on_the_sim_stores_and_writes_the_offsets_then_changes_nothing(
    fresh_state, capsys
):
    assert main(["calibrate", "arm", "--yes"]) == 0
    out = capsys.readouterr().out
    (path,) = fresh_state.glob("arm-SIM-*.yaml")
    assert f"wrote {path.name}" in out and "stored in the board's flash" in out
    calibration = load_robot(path).calibration
    assert calibration is not None and len(calibration.home_offset_ticks) == 3
    text = path.read_text()
    assert main(["calibrate", "arm", "--yes"]) == 0
    out = capsys.readouterr().out
    assert "nothing changed on the board" in out and "unchanged" in out
    assert path.read_text() == text
    with connect("sim") as robot:  # the board kept it: a new connection is calibrated
        assert robot.status().calibrated
        np.testing.assert_allclose(robot.status().q, 0.0, atol=0.01)


def test_after_calibrate_arm_the_sort_mission_runs_calibrated_and_sorts(fresh_state, capsys):
    assert main(["calibrate", "arm", "--yes", "--robot", "my-arm.yaml"]) == 0
    result = run_mission(SORT, report_path=fresh_state / "report.json")
    assert result.outcome == "success", result.reason
    assert result.report.extra["calibration"] == "calibrated"
    assert all(o["done"]["placed"] for o in result.report.to_dict()["objects"])


def test_a_fresh_sim_run_warns_and_homes_the_arm_as_calibrate_arm_would(fresh_state):
    result = run_mission(ROOT / "missions" / "skills" / "approach.yaml",
                         report_path=fresh_state / "r.json")  # fmt: skip
    assert result.outcome == "success", result.reason
    assert result.report.extra["calibration"] == "homed at power-up"
    log = json.loads((fresh_state / "r.json").read_text())
    assert any("not calibrated: homing it" in str(entry) for entry in log["log"])


def test_the_calibrate_node_homes_an_arm_inside_the_tree(fresh_state):
    mission = fresh_state / "home.yaml"
    mission.write_text(
        "name: home-first\ndevice: sim\nrate_hz: 100\ntimeout_s: 20\n"
        "tree: {sequence: [calibrate, home]}\n"
    )
    result = run_mission(mission, report_path=fresh_state / "r.json", allow_uncalibrated=True)
    assert result.outcome == "success", result.reason
    assert result.report.extra["calibration"] == "allowed uncalibrated"
    with connect("sim") as robot:
        assert robot.status().calibrated  # the node stored it in the board's flash


def test_a_calibrated_arm_away_from_the_pose_is_refused(fresh_state):
    with connect("sim") as robot:
        calibrate_arm(robot)
        move_to(robot, robot.description.home_rad)
        with pytest.raises(CalibrationError, match="from the calibration pose"):
            calibrate_arm(robot)


def test_calibrate_errors_are_clear(fresh_state, capsys):
    # Exit statuses as for every command: 2 a wrong option or file, 3 the device.
    assert main(["calibrate", "arm", "--yes", "--device", "hid"]) == 3
    assert "no HID device" in capsys.readouterr().err
    assert main(["calibrate", "arm", "--yes", "--robot", str(builtin_robot_path())]) == 2
    assert "packaged robot description" in capsys.readouterr().err
    for bad in ("0", "nan", "inf"):  # inf would average for ever
        assert main(["calibrate", "arm", "--yes", "--average-s", bad]) == 2
        assert "argument --average-s: must be" in capsys.readouterr().err
    assert main(["calibrate", "load-cells", "--robot", "absent.yaml", "--mass-kg", "0.25"]) == 2
    assert "absent.yaml does not exist; run `arborist calibrate arm" in capsys.readouterr().err
    for mass in ("0", "-0.1"):
        assert main(["calibrate", "load-cells", "--mass-kg", mass]) == 2
        assert "must be a known weight > 0 kg" in capsys.readouterr().err
    assert main(["calibrate", "load-cells"]) == 2
    assert "at least one known mass" in capsys.readouterr().err
    args = ["calibrate", "load-cells", "--device", "hid", "--robot", "x.yaml", "--mass-kg", "1"]
    (fresh_state / "x.yaml").write_text(builtin_robot_path().read_text())
    assert main(args) == 3
    assert "no HID device" in capsys.readouterr().err
    assert not list(fresh_state.glob("arm-*.yaml"))  # nothing was written


def test_calibrate_load_cells_fits_the_simulated_cells_and_judges_the_weight_classes(
    fresh_state, capsys
):
    assert main(["calibrate", "arm", "--yes", "--robot", "arm.yaml"]) == 0
    args = ["calibrate", "load-cells", "--robot", "arm.yaml", "--mass-kg", "0.25",
            "--mass-kg", "0.1", "--mission", str(SORT), "--yes"]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "class light [0, 100) g: can be told apart" in out
    fitted = load_robot(fresh_state / "arm.yaml")
    packaged = load_robot(builtin_robot_path())
    for j in (1, 2):  # the simulated cells are the packaged description's
        cell, truth = fitted.joints[j].load_cell, packaged.joints[j].load_cell
        assert cell.offset_counts == pytest.approx(truth.offset_counts, abs=1.0)
        assert cell.scale_nm_per_count == pytest.approx(truth.scale_nm_per_count, rel=0.02)
        assert cell.noise_counts == pytest.approx(truth.noise_counts, rel=0.3)
    assert "arborist calibrate load-cells:" in (fresh_state / "arm.yaml").read_text()
    # A noisy cell and a short weigh window: the classes can no longer be told apart.
    noisy = [*args, "--window-s", "0.01", "--sim-fault", "noisy:2"]
    assert main(noisy) == 1
    assert "CANNOT be told apart" in capsys.readouterr().out


def test_calibrate_arm_over_hid_writes_the_boards_description(fresh_state, fake_hid, capsys):
    assert main(["calibrate", "arm", "--yes", "--device", "hid:ARM-A"]) == 0
    out = capsys.readouterr().out
    assert "wrote arm-ARM-A.yaml" in out
    assert load_robot(fresh_state / "arm-ARM-A.yaml").calibration is not None
    assert fake_hid.board.calibrated


def test_a_run_on_an_uncalibrated_hid_board_is_refused_and_nothing_moves(fresh_state, fake_hid):
    report = fresh_state / "refused.json"
    code = main(["run", str(SORT), "--device", "hid", "--no-view", "--report", str(report)])
    assert code == 3
    data = json.loads(report.read_text())
    assert data["outcome"] == "error" and "not calibrated" in data["reason"]
    from arborist.drivers.codec import CODEC

    setpoints = [CODEC.decode_request(w[1:]) for w in fake_hid.board.writes if w[1] == 37]
    assert all(s.fields["enable"] == 0 for s in setpoints)  # nothing was enabled


def test_load_cells_that_do_not_feel_the_load_are_a_clear_error_over_hid(
    fresh_state, fake_hid, capsys
):
    assert main(["calibrate", "arm", "--yes", "--device", "hid", "--robot", "arm.yaml"]) == 0
    args = ["calibrate", "load-cells", "--device", "hid", "--robot", "arm.yaml",
            "--mass-kg", "0.25", "--yes", "--average-s", "0.1"]  # fmt: skip
    assert main(args) == 1  # it ran, and the calibration did not succeed
    err = capsys.readouterr().err
    assert "does not feel the load" in err and "shoulder" in err
