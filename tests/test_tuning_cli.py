"""`arborist tune`: step tests print their figures and write a PNG and a CSV; --auto writes a
gain schedule to a copy of the description, never to the shipped one."""

import csv

import arborist._firmware  # noqa: F401  (pip install -e builds it; a missing build fails)
import pytest

from arborist.cli import main
from arborist.robot import RobotDescription, builtin_robot_path, load_robot

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_a_step_test_prints_metrics_and_writes_png_and_csv(tmp_path, capsys):
    plot, table = tmp_path / "elbow.png", tmp_path / "elbow.csv"
    code = main(["tune", "--joint", "elbow", "--step", "-15", "--payload", "100",
                 "--gains", "40,60,2", "--gains", "40,60,0.8", "--duration", "0.8",
                 "--plot", str(plot), "--csv", str(table)])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "elbow: -15 deg step, payload 100 g, sim" in out
    for header in ("rise s", "overshoot %", "settling s", "ss error mrad"):
        assert header in out
    assert out.count("40,60,2 ") == 2 and out.count("40,60,0.8 ") == 2  # with and without gc
    assert plot.read_bytes().startswith(PNG_MAGIC)
    with table.open() as handle:
        rows = list(csv.DictReader(handle))
    runs = {r["run"] for r in rows}
    assert runs == {"0", "1", "2", "3"}
    assert {r["gravity_compensation"] for r in rows} == {"0", "1"}
    first = rows[0]
    assert first["joint"] == "elbow" and first["payload_g"] == "100" and first["kd"] == "2"
    assert float(rows[-1]["t_s"]) == pytest.approx(0.8)
    assert "q_elbow_rad" in first and "torque_shoulder_nm" in first


def test_one_feed_forward_setting_runs_once(tmp_path, capsys):
    code = main(["tune", "--joint", "0", "--no-gravity-comp", "--duration", "0.5",
                 "--plot", str(tmp_path / "p.png"), "--csv", str(tmp_path / "c.csv")])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert " off " in out and " on " not in out


def test_a_step_past_the_limits_is_an_error_and_writes_nothing(tmp_path, capsys):
    code = main(["tune", "--joint", "base", "--step", "120", "--plot", str(tmp_path / "p.png")])
    assert code == 2  # the request is wrong: nothing moved
    assert "joint 'base'" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists()


def test_auto_writes_a_schedule_to_the_output_copy(tmp_path, capsys):
    output = tmp_path / "arm.yaml"
    shipped = builtin_robot_path().read_text()
    code = main(["tune", "--auto", "--joint", "shoulder", "--classes", "empty:0,heavy:250",
                 "--budget", "16", "--output", str(output), "--plot", str(tmp_path / "a.png"),
                 "--csv", str(tmp_path / "a.csv")])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0, out
    assert builtin_robot_path().read_text() == shipped
    tuned = load_robot(output)
    default = RobotDescription.default()
    assert [e.payload_class for e in tuned.gain_schedule] == ["empty", "heavy"]
    for entry in tuned.gain_schedule:
        assert entry.gains[0] == default.joints[0].gains  # untuned joints keep their gains
        assert entry.gains[1] != default.joints[1].gains
    assert "meets the target" in out
    assert (tmp_path / "a.png").read_bytes().startswith(PNG_MAGIC)
    with (tmp_path / "a.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    # Per class: default and tuned gains, each with and without the gravity feed-forward.
    assert len(rows) == 2 * 2 * 2
    assert {(r["gains"], r["gravity_compensation"]) for r in rows} == {
        ("default", "0"), ("default", "1"), ("tuned", "0"), ("tuned", "1")
    }  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--auto"], "--auto needs --output PATH"),
        (["--auto", "--in-place"], "--in-place needs --robot PATH"),
        (["--auto", "--device", "hid", "--output", "x.yaml"], "simulator only"),
        (["--auto", "--gains", "1,1,1", "--output", "x.yaml"], "--gains and --auto"),
        (["--output", "x.yaml"], "go with --auto"),
        (["--joint", "wrist"], "unknown joint 'wrist'"),
        (["--step", "nan"], "argument --step: must be a finite number"),
        (["--auto", "--classes", "a:5,b:1", "--output", "x.yaml"], "increasing"),
    ],
)
def test_bad_requests_fail_with_one_line(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(["tune", *argv]) == 2  # invalid input, as for every command
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_in_place_refuses_the_shipped_description(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shipped = builtin_robot_path().read_text()
    code = main(["tune", "--auto", "--in-place", "--robot", str(builtin_robot_path()),
                 "--joint", "0", "--classes", "empty:0"])  # fmt: skip
    assert code == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert builtin_robot_path().read_text() == shipped


def test_bad_gains_are_a_usage_error(capsys):
    assert main(["tune", "--gains", "1,2"]) == 2  # the CLI turns argparse's exit into status 2
    assert "expected KP,KI,KD" in capsys.readouterr().err


def test_in_place_updates_a_copy_that_already_has_a_schedule(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    arm = tmp_path / "arm.yaml"
    first = ["tune", "--auto", "--joint", "base", "--classes", "empty:0,heavy:250",
             "--budget", "3", "--output", str(arm)]  # fmt: skip
    main(first)  # exit status depends on whether 3 runs meet the target; the file is written
    assert len(load_robot(arm).gain_schedule) == 2
    # The simulator is built from the copy, schedule and all; the old block is replaced.
    main(["tune", "--auto", "--robot", str(arm), "--in-place", "--joint", "elbow",
          "--classes", "light:100", "--budget", "3"])  # fmt: skip
    capsys.readouterr()
    (entry,) = load_robot(arm).gain_schedule
    assert entry.payload_class == "light"
    assert arm.read_text().count("gain_schedule:") == 1


def test_a_board_that_is_not_there_is_a_device_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["tune", "--device", "hid", "--joint", "elbow"]) == 3  # as for every command
    assert "arborist tune:" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


def test_a_search_that_misses_its_target_exits_1_and_keeps_the_best_gains(tmp_path, capsys):
    output = tmp_path / "arm.yaml"
    code = main(["tune", "--auto", "--joint", "elbow", "--classes", "empty:0", "--budget", "1",
                 "--settling", "0.001", "--output", str(output), "--plot", str(tmp_path / "a.png"),
                 "--csv", str(tmp_path / "a.csv")])  # fmt: skip
    assert code == 1
    assert "did not meet the target" in capsys.readouterr().err
    assert [e.payload_class for e in load_robot(output).gain_schedule] == ["empty"]


def test_an_output_that_cannot_be_written_is_refused_before_the_arm_moves(tmp_path, capsys):
    folder = tmp_path / "a-folder"
    folder.mkdir()
    assert main(["tune", "--joint", "elbow", "--plot", str(folder)]) == 2
    assert f"--plot {folder}: is a folder, not a file" in capsys.readouterr().err
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["tune", "--joint", "elbow", "--csv", str(blocker / "x.csv")]) == 2
    assert f"cannot write in {blocker}" in capsys.readouterr().err
