"""SIGINT and SIGTERM at any moment of a sim run leave a valid report and a whole recording."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_mission_support import ROOT

from arborist import signals

SORT = str(ROOT / "missions/sort.yaml")
#: the interpreter's own start-up and argument parsing (before `arborist` knows the report), s
STARTUP_S = 0.25
CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}


def start_run(report: Path) -> subprocess.Popen:
    env = {**os.environ, "ARBORIST_NO_VIEW": "1"}
    return subprocess.Popen(
        # --realtime: the run lasts far longer than the latest moment a test signals it at
        [sys.executable, "-m", "arborist", "run", SORT, "--realtime", "--report", str(report)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def recorded_ticks(report: Path) -> int:
    """The recording beside the report (<run>.mcap) reads back whole, with its summary (the
    shut-down finished it); returns the last tick of its tree status (0 if none yet)."""
    from arborist.recording.reader import load_run

    recording = report.with_suffix(".mcap")
    if not recording.exists():
        return 0
    log = load_run(report)
    assert log.complete, f"{recording.name} was not finished: {log.damage}"
    return max((event.tick for event in log.tree_events), default=0)


def moments(count: int, seed: int) -> list[tuple[float, int]]:
    """(delay s, signal): half in the first 0.5 s (start-up, validation, connecting), half
    while the tree runs; SIGINT and SIGTERM alternately."""
    rng = random.Random(seed)
    early = [rng.uniform(STARTUP_S, 0.5) for _ in range(count // 2)]
    later = [rng.uniform(0.5, 3.0) for _ in range(count - count // 2)]
    kinds = [signal.SIGINT, signal.SIGTERM]
    return [(delay, kinds[i % 2]) for i, delay in enumerate(early + later)]


@pytest.mark.parametrize(("delay_s", "signum"), moments(6, seed=13))
def test_a_signal_at_any_moment_leaves_a_report_and_whole_recordings(tmp_path, delay_s, signum):
    report = tmp_path / "r.json"
    run = start_run(report)
    time.sleep(delay_s)
    if run.poll() is not None:
        pytest.fail(f"the run ended before {delay_s:.2f} s; pick a longer mission")
    run.send_signal(signum)
    _, err = run.communicate(timeout=60)
    assert "Traceback" not in err
    assert run.returncode == CODES[signum], err
    data = json.loads(report.read_text(encoding="utf-8"))
    assert data["outcome"] == "interrupted"
    assert signal.Signals(signum).name in data["reason"]
    ticks = recorded_ticks(report)
    if data["ticks"]:
        assert ticks >= 1  # the recording holds what was recorded so far


def test_sighup_is_a_clean_end_too(tmp_path):
    report = tmp_path / "r.json"
    run = start_run(report)
    time.sleep(1.0)
    run.send_signal(signal.SIGHUP)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 129, err
    assert json.loads(report.read_text())["outcome"] == "interrupted"


def test_a_second_signal_does_not_cut_the_shut_down_short(tmp_path):
    report = tmp_path / "r.json"
    run = start_run(report)
    time.sleep(1.5)
    run.send_signal(signal.SIGINT)
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert json.loads(report.read_text())["outcome"] == "interrupted"


def test_handlers_are_restored_after_an_in_process_command():
    before = signal.getsignal(signal.SIGTERM)
    with signals.handled():
        assert signals.installed() and signal.getsignal(signal.SIGTERM) is not before
    assert signal.getsignal(signal.SIGTERM) is before and not signals.installed()


def test_a_plugins_own_keyboard_interrupt_is_not_a_signal():
    with signals.handled():
        assert not signals.is_signal(KeyboardInterrupt())
        assert signals.is_signal(signals.Interrupted())
        assert signals.is_signal(signals.Terminated(signal.SIGTERM))
    assert signals.is_signal(KeyboardInterrupt())  # a library caller's Ctrl-C


SELF_SIGNAL_NODE = '''
import os
import signal

from arborist.behaviours import Node, Param, Status


class Signal(Node):
    """Send this process a signal on the third tick."""

    type_name = "send_signal"
    signum = Param(int, 15)

    def initialise(self) -> None:
        self.ticks = 0

    def update(self) -> Status:
        self.ticks += 1
        if self.ticks == 3:
            os.kill(os.getpid(), self.signum)
        return Status.RUNNING
'''


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_mid_run_holds_the_arm(tmp_path, signum):
    from test_mission_support import write

    from arborist.drivers import connect
    from arborist.mission import run_mission

    write(tmp_path, "plugins/nodes.py", SELF_SIGNAL_NODE)
    path = write(
        tmp_path,
        "m.yaml",
        f"device: mock\nplugins: plugins\ntree: {{send_signal: {{signum: {int(signum)}}}}}\n",
    )
    calls = []

    def spy_connect(device, mission, seed, realtime):
        robot = connect(device, robot=mission.robot, seed=seed)
        stop, close = robot.stop, robot.close
        robot.stop = lambda: (calls.append("stop"), stop())[1]
        robot.close = lambda: (calls.append("close"), close())[1]
        return robot

    with signals.handled():
        result = run_mission(path, report_path=tmp_path / "r.json", connect=spy_connect)
    assert result.outcome == "interrupted" and result.exit_code == CODES[signum]
    assert calls[0] == "stop" and "close" in calls
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["ticks"] == 2 and signal.Signals(signum).name in data["reason"]
