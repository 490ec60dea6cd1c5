"""`arborist device list | status`."""

from __future__ import annotations

import pytest

from arborist.cli import main


def test_status_prints_one_line(capsys):
    assert main(["device", "status", "--device", "mock"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and out[0].startswith("[mock] t=") and "45.00" in out[0]


def test_watch_for_a_duration(capsys):
    assert main(["device", "status", "--device", "mock", "--watch", "--duration", "0.3"]) == 0
    assert len(capsys.readouterr().out.strip().splitlines()) == 3


def test_list_without_a_board_says_so(monkeypatch, capsys):
    import arborist.drivers

    monkeypatch.setattr(arborist.drivers, "list_hid_devices", lambda: [])
    assert main(["device", "list"]) == 1
    assert "3742:0007" in capsys.readouterr().out


def test_list_shows_each_board(monkeypatch, capsys):
    import arborist.drivers

    board = {"path": b"/dev/hidraw3", "vendor_id": 0x3742, "product_id": 7, "serial_number": "A1"}
    monkeypatch.setattr(arborist.drivers, "list_hid_devices", lambda: [board])
    assert main(["device", "list"]) == 0
    assert "/dev/hidraw3  3742:0007  serial=A1" in capsys.readouterr().out


def test_missing_hid_board_is_a_clear_device_error(capsys):
    assert main(["device", "status", "--device", "hid"]) == 3  # as for every command
    assert "3742:0007" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("--rate-hz", "nan", "must be a finite number"),
        ("--rate-hz", "0", "must be > 0"),
        ("--rate-hz", "1e9", "must be <= 1000 Hz"),  # a hang: robot time barely moving
        ("--duration", "inf", "must be a finite number"),
        ("--duration", "-1", "must be > 0"),
    ],
)
def test_watch_refuses_rates_and_durations_it_cannot_keep(capsys, option, value, message):
    assert main(["device", "status", "--device", "mock", "--watch", option, value]) == 2
    captured = capsys.readouterr()
    assert message in captured.err and option in captured.err
    assert captured.out == ""  # refused before connecting


def test_a_bad_robot_description_is_invalid_input(tmp_path, capsys):
    bad = tmp_path / "arm.yaml"
    bad.write_text("name: [unclosed\n")
    assert main(["device", "status", "--device", "mock", "--robot", str(bad)]) == 2
    assert str(bad) in capsys.readouterr().err


def test_a_host_that_cannot_list_boards_is_a_device_error(monkeypatch, capsys):
    import arborist.drivers
    from arborist.drivers import DeviceError

    def refuse():
        raise DeviceError("hidapi is not installed")

    monkeypatch.setattr(arborist.drivers, "list_hid_devices", refuse)
    assert main(["device", "list"]) == 3
    assert "hidapi is not installed" in capsys.readouterr().err


def test_list_shows_each_arm_with_its_serial_and_calibration_and_the_sim(
    monkeypatch, tmp_path, capsys
):
    import sys

    from test_drivers_hid import FakeHid

    monkeypatch.setenv("ARBORIST_STATE_DIR", str(tmp_path))
    fake = FakeHid(serials=("ARM-A", "ARM-B"))
    fake.boards[b"fake-hidraw1"].calibrated = False
    monkeypatch.setitem(sys.modules, "hid", fake)
    assert main(["device", "list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "serial=ARM-A  calibrated  (--device hid:ARM-A)" in lines[0]
    assert "serial=ARM-B  NOT calibrated  (--device hid:ARM-B)" in lines[1]
    assert lines[2].startswith("sim  arm 0  serial=SIM-") and "NOT calibrated" in lines[2]


def test_device_hid_serial_picks_that_board(monkeypatch, capsys):
    import sys

    from test_drivers_hid import FakeHid

    from arborist.drivers import DeviceNotFound, connect

    fake = FakeHid(serials=("ARM-A", "ARM-B"))
    monkeypatch.setitem(sys.modules, "hid", fake)
    with connect("hid:ARM-B") as robot:
        assert robot.serial == "ARM-B" and fake.opened_path == b"fake-hidraw1"
    with pytest.raises(DeviceNotFound, match=r"serial number 'ARM-C'.*ARM-A, ARM-B"):
        connect("hid:ARM-C")
    assert main(["device", "status", "--device", "hid:ARM-A"]) == 0
    with pytest.raises(ValueError, match="hid:SERIAL"):
        connect("sim:X")
