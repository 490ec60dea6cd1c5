"""A run's files: atomic reports, one live run per report path, failing disks, no clobbering."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_mission_support import ROOT, write

from arborist.cli import main
from arborist.mission import run_mission
from arborist.mission.runfiles import ReportLock, RunFileError, write_atomic

FALLBACK = str(ROOT / "missions/examples/fallback.yaml")
EXIT_WRITE_ERROR = 4


def arborist(*args: str, cwd: Path | None = None, timeout: float = 120):
    env = {**os.environ, "ARBORIST_NO_VIEW": "1"}
    return subprocess.run(
        [sys.executable, "-m", "arborist", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
    )


def test_a_report_path_that_is_a_folder_or_a_device_is_refused_before_the_run(tmp_path, capsys):
    report = tmp_path / "r.json"
    report.mkdir()
    assert main(["run", FALLBACK, "--report", str(report)]) == EXIT_WRITE_ERROR
    err = capsys.readouterr().err
    assert f"arborist: cannot write {report}: it is a folder" in err
    assert "Traceback" not in err and "success" not in err  # nothing ran
    assert main(["run", FALLBACK, "--report", "/dev/null"]) == EXIT_WRITE_ERROR
    assert "cannot write /dev/null: it is not a regular file" in capsys.readouterr().err
    assert Path("/dev/null").is_char_device()


def test_a_report_that_becomes_a_folder_during_the_run_is_exit_4_after_it(tmp_path):
    report = tmp_path / "r.json"

    def plant_folder(snapshot):
        report.mkdir(exist_ok=True)

    result = run_mission(FALLBACK, device="mock", report_path=report, observers=[plant_folder])
    assert result.outcome == "success" and result.exit_code == EXIT_WRITE_ERROR
    assert result.write_error == f"cannot write {report}: it is a folder"


def test_a_report_folder_that_cannot_be_made_is_exit_4(tmp_path, capsys):
    (tmp_path / "file").write_text("not a folder")
    report = tmp_path / "file" / "runs" / "r.json"
    assert main(["run", FALLBACK, "--report", str(report)]) == EXIT_WRITE_ERROR
    assert "cannot make its folder" in capsys.readouterr().err


def test_a_full_disk_is_exit_4_and_the_run_still_ends_safely(tmp_path, monkeypatch, capsys):
    real_write = os.write

    def full(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(".tmp"):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(os, "write", full)
    result = run_mission(FALLBACK, device="mock", report_path=tmp_path / "r.json")
    assert result.outcome == "success" and result.exit_code == EXIT_WRITE_ERROR
    assert "no space left on the disk" in result.write_error
    assert not (tmp_path / "r.json").exists()
    assert not list(tmp_path.glob(".r.json.*"))  # the temporary file is gone too


class _FillingDisk:
    """Stands in for an MCAP channel whose writes fail (a full disk) after `room` messages."""

    def __init__(self, channel, room: list[int]):
        self.channel, self.room = channel, room

    def log(self, data, stamp):
        if self.room[0] <= 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        self.room[0] -= 1
        self.channel.log(data, stamp)


def test_a_recording_cut_short_keeps_the_outcome_the_report_and_says_what_was_lost(
    tmp_path, monkeypatch, capsys
):
    from arborist.recording import writer
    from arborist.recording.reader import load_run

    made = writer.McapLog.__init__
    room = [300]  # messages: the disk fills in the middle of the sort

    def filling(self, *args, **kwargs):
        made(self, *args, **kwargs)
        self._channels = {t: _FillingDisk(c, room) for t, c in self._channels.items()}

    monkeypatch.setattr(writer.McapLog, "__init__", filling)
    report = tmp_path / "r.json"
    code = main(["run", str(ROOT / "missions/sort.yaml"), "--no-view", "--report", str(report)])
    err = capsys.readouterr().err
    assert code == EXIT_WRITE_ERROR and "Traceback" not in err
    document = json.loads(report.read_text())
    assert document["outcome"] == "success" and len(document["objects"]) == 6
    lost = [e for e in document["errors"] if "the recording was cut short" in e]
    assert len(lost) == 1 and "No space left on device" in lost[0] and "not recorded" in lost[0]
    assert "the recording was cut short" in err and "s of robot time" in err
    log = load_run(report)  # what came before the failure reads back
    assert len(log.telemetry) > 0 and log.end_s < document["duration_s"]


def _mount_tiny_tmpfs(folder: Path) -> bool:
    folder.mkdir()
    if os.geteuid() != 0:
        return False
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)])
    return done.returncode == 0


def test_a_really_full_tmpfs(tmp_path):
    disk = tmp_path / "disk"
    if not _mount_tiny_tmpfs(disk):
        pytest.skip("needs root to mount a tmpfs (the monkeypatched test above covers ENOSPC)")
    try:
        fd = os.open(disk / "filler", os.O_WRONLY | os.O_CREAT)
        with pytest.raises(OSError):
            while True:
                os.write(fd, b"\0" * 4096)
        os.close(fd)
        result = arborist("run", FALLBACK, "--report", str(disk / "r.json"))
        assert result.returncode == EXIT_WRITE_ERROR, result.stderr
        assert "no space left on the disk" in result.stderr
        assert "Traceback" not in result.stderr
    finally:
        subprocess.run(["umount", str(disk)])


def test_a_planted_symlink_is_replaced_never_followed(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    report = tmp_path / "r.json"
    (tmp_path / "r.json.tmp").symlink_to(victim)  # the old fixed temporary name
    report.symlink_to(victim)
    result = run_mission(FALLBACK, device="mock", report_path=report)
    assert result.exit_code == 0
    assert victim.read_text() == "precious"
    assert not report.is_symlink() and json.loads(report.read_text())["outcome"] == "success"


def test_temporary_names_are_unpredictable(tmp_path, monkeypatch):
    seen = []
    real_replace = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (seen.append(Path(a).name), real_replace(a, b)))
    write_atomic(tmp_path / "r.json", "1")
    write_atomic(tmp_path / "r.json", "2")
    assert len(set(seen)) == 2 and all(n.startswith(".r.json.") for n in seen)
    assert (tmp_path / "r.json").read_text() == "2"


def test_a_second_run_on_a_held_report_path_is_refused(tmp_path, capsys):
    report = tmp_path / "r.json"
    with ReportLock(report):
        assert main(["run", FALLBACK, "--report", str(report)]) == EXIT_WRITE_ERROR
        err = capsys.readouterr().err
        assert f"is in use by another live run (pid {os.getpid()})" in err
        assert not report.exists()
    assert main(["run", FALLBACK, "--report", str(report)]) == 0  # released: the path is free


def test_two_live_runs_on_one_path(tmp_path):
    # The first run waits far longer than a loaded machine needs to start the second, and is
    # then ended by Ctrl-C: the test does not depend on how fast processes start.
    slow = write(
        tmp_path,
        "slow.yaml",
        "device: mock\nrate_hz: 20\ntree: {wait: {seconds: 120}}\n",
    )
    report = tmp_path / "r.json"
    env = {**os.environ, "ARBORIST_NO_VIEW": "1"}
    first = subprocess.Popen(
        [sys.executable, "-m", "arborist", "run", str(slow), "--realtime", "--report", str(report)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        lock = report.with_name("r.json.lock")
        deadline = time.monotonic() + 30
        while not lock.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        second = arborist("run", str(slow), "--report", str(report))
    finally:
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=60)
    assert second.returncode == EXIT_WRITE_ERROR and "in use by another live run" in second.stderr
    assert first.returncode == 130, err
    assert json.loads(report.read_text())["outcome"] == "interrupted"
    assert report.with_name("r.mcap").stat().st_size > 0  # what was recorded is kept
    assert not lock.exists()


def test_a_stale_lock_of_a_dead_run_is_taken_over(tmp_path):
    report = tmp_path / "r.json"
    report.with_name("r.json.lock").write_text("999999\n")
    assert run_mission(FALLBACK, device="mock", report_path=report).exit_code == 0


def test_a_rerun_removes_the_previous_report_and_recordings(tmp_path):
    report = tmp_path / "r.json"
    assert run_mission(FALLBACK, device="mock", report_path=report, record=True).exit_code == 0
    recording = report.with_name("r.mcap")
    assert recording.exists()
    invalid = write(tmp_path, "bad.yaml", "tree: nosuchnode\n")
    result = run_mission(invalid, report_path=report, record=True)
    assert result.outcome == "invalid"
    assert json.loads(report.read_text())["outcome"] == "invalid"
    assert not recording.exists()  # nothing of the previous run sits beside the new report


def test_a_failed_hid_run_leaves_the_sim_runs_files_alone(tmp_path):
    good = arborist("run", FALLBACK, "--device", "sim", cwd=tmp_path)
    assert good.returncode == 0, good.stderr
    sim_report = tmp_path / "runs/fallback-sim-0.json"
    before = {p.name: p.read_bytes() for p in (tmp_path / "runs").iterdir()}
    assert "fallback-sim-0.mcap" in before
    bad = arborist("run", FALLBACK, "--device", "hid", cwd=tmp_path)
    assert bad.returncode == 3 and "Traceback" not in bad.stderr
    assert json.loads((tmp_path / "runs/fallback-hid-0.json").read_text())["outcome"] == "error"
    for name, data in before.items():
        assert (tmp_path / "runs" / name).read_bytes() == data
    assert json.loads(sim_report.read_text())["outcome"] == "success"


def test_write_atomic_errors_are_run_file_errors(tmp_path):
    with pytest.raises(RunFileError, match="it is a folder"):
        write_atomic(tmp_path, "x")
