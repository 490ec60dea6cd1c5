"""`arborist device check` on the simulator: all rows pass on a healthy arm, and each scripted
fault (reversed joint, stuck encoder, noisy load cell, silent board) fails exactly its row."""

from __future__ import annotations

import math

import numpy as np
import pytest

from arborist.cli import main
from arborist.drivers import connect
from arborist.drivers.commissioning import FAIL, PASS, run_check

ROWS = ["link", "calibration", "load cells", "encoders", "polarity", "limits", "watchdog"]


def check(**sim_options):
    """Run the check on a fresh simulated arm; (rows by name, the robot it used)."""
    robots = []

    def open_robot():
        robots.append(connect("sim", persist=False, sim_options=sim_options))
        return robots[-1]

    rows = run_check(open_robot, report=lambda row: None)
    return {row.name: row for row in rows}, robots[0] if robots else None


def failed(rows) -> list[str]:
    return [name for name, row in rows.items() if row.result == FAIL]


def test_a_healthy_simulated_arm_passes_every_row():
    rows, _ = check()
    assert list(rows) == ROWS
    assert all(row.result == PASS for row in rows.values()), {n: r.detail for n, r in rows.items()}
    link = rows["link"].data
    assert link["min_ms"] <= link["median_ms"] <= link["p99_ms"]
    assert sum(link["histogram"]) == 200


@pytest.mark.parametrize("joint", [0, 1, 2])
@pytest.mark.parametrize("wiring", ["reversed_motor", "reversed_encoder"])
def test_a_reversed_joint_fails_polarity_names_the_lines_and_is_stopped(wiring, joint):
    rows, robot = check(**{wiring: [joint]})
    assert failed(rows) == ["polarity"]
    detail = rows["polarity"].detail
    assert f"joint {joint} '" in detail and "motor_polarity (" in detail and ".yaml:" in detail
    true_q = np.asarray(robot.plant.true_state()["q_rad"])
    assert abs(math.degrees(true_q[joint])) < 10.0  # stopped before it ran away


def test_a_stuck_encoder_fails_the_encoder_row():
    rows, _ = check(stuck_encoder=[1])
    assert failed(rows) == ["encoders"]
    assert "joint 1 'shoulder' reading changed 0.0 ticks" in rows["encoders"].detail


def test_a_noisy_load_cell_fails_the_load_cell_row():
    rows, _ = check(load_cell_noise_counts=[2.0, 60.0, 2.0])
    assert failed(rows) == ["load cells"]
    assert "shoulder" in rows["load cells"].detail and "base" not in rows["load cells"].detail


def test_a_silent_board_fails_the_link_row_and_runs_nothing_else():
    rows, _ = check(silent=True)
    assert failed(rows) == ["link"]
    assert all(rows[name].result == "skip" for name in ROWS[1:])


def test_the_cli_exits_0_when_all_pass_and_1_when_a_row_fails(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ARBORIST_STATE_DIR", str(tmp_path))
    assert main(["device", "check", "--no-limits"]) == 0
    assert "6/7 rows pass, 1 skipped" in capsys.readouterr().out  # --no-limits
    assert main(["device", "check", "--sim-fault", "stuck:2", "--no-limits"]) == 1
    out = capsys.readouterr().out
    assert "failed: encoders" in out
    assert main(["device", "check", "--sim-fault", "bogus:1"]) == 2  # a usage error
    assert "unknown simulator fault 'bogus'" in capsys.readouterr().err


def test_over_hid_the_check_runs_and_catches_a_board_without_a_watchdog(monkeypatch, capsys):
    """The fake hidapi board follows setpoints at once and never holds on silence."""
    import sys

    from test_drivers_hid import FakeHid

    monkeypatch.setitem(sys.modules, "hid", FakeHid(serials=("ARM-A",)))
    assert main(["device", "check", "--device", "hid:ARM-A", "--no-limits"]) == 1
    out = capsys.readouterr().out
    assert "serial ARM-A" in out and "watchdog     FAIL  silent" in out and "held=False" in out
    # (the link row's p99 round trip depends on how busy this host is: not asserted)
    for row in ("calibration", "load cells", "encoders", "polarity"):
        assert f"{row:12} pass" in out
