"""`arborist device list | status`."""

from __future__ import annotations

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


def test_missing_hid_board_is_a_clear_error(capsys):
    assert main(["device", "status", "--device", "hid"]) == 1
    assert "3742:0007" in capsys.readouterr().err
