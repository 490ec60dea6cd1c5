"""Replaying a run into the scene: runs of the older format (telemetry CSV + tree log) and
recorded mission runs (MCAP)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import py_trees
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arborist.view import LiveView, ReplayError, load_recording, play, run_files
from arborist.view.backend import RecordingSink
from arborist.view.replay import load_tree_log
from arborist.view.tree_panel import TreeLayout


def _root():
    return py_trees.composites.Sequence(
        "Sort",
        memory=True,
        children=[
            py_trees.behaviours.TickCounter("approach", 2, py_trees.common.Status.SUCCESS),
            py_trees.behaviours.Success("place"),
        ],
    )


_LETTER = {"RUNNING": "R", "SUCCESS": "S", "FAILURE": "F", "INVALID": "I"}


def _record(path, ticks=3, with_q=True):
    """A tree log of the older format (what runs recorded before MCAP), written by hand."""
    root = _root()
    layout = TreeLayout.from_root(root)
    lines = [{"type": "tree", "version": 1, "rows": layout.to_json()}]
    for k in range(ticks):
        root.tick_once()
        statuses = {str(n.id): n.status.value for n in root.iterate()}
        line = {"type": "tick", "tick": k + 1, "t": round(0.1 * k, 6)}
        line["status"] = "".join(_LETTER[statuses[r.id]] for r in layout.rows)
        if with_q:
            line["q"] = [0.1 * k, 0.5, 0.0]
            line["gripper"] = 0.5
        lines.append(line)
    Path(path).write_text("".join(json.dumps(x) + "\n" for x in lines))
    return root


def test_tree_log_round_trip(tmp_path):
    path = tmp_path / "run.tree.jsonl"
    _record(path)
    log = load_tree_log(path)
    assert len(log.time_s) == 3
    layout, statuses = log.statuses_at(2)
    assert [statuses[r.id] for r in layout.rows] == ["SUCCESS"] * 3
    np.testing.assert_allclose(log.q_rad[2], [0.2, 0.5, 0.0])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("not json\n", ":1: not JSON"),
        ('{"type": "tick", "status": "R"}\n', ":1: a tick before any tree line"),
        ('{"type": "tree", "version": 7, "rows": []}\n', "version 7 is not supported"),
        (
            '{"type": "tree", "version": 1, "rows": [{"id": "a", "name": "x", "depth": 0}]}\n'
            '{"type": "tick", "status": "RS"}\n',
            ":2: status must be text of 1 letters",
        ),
        (
            '{"type": "tree", "version": 1, "rows": [{"id": "a", "name": "x", "depth": 0}]}\n'
            '{"type": "tick", "status": "X"}\n',
            ":2: unknown status letters",
        ),
        (
            '{"type": "tree", "version": 1, "rows": [{"id": "a", "name": "x", "depth": 0}]}\n'
            '{"type": "tick", "t": 1, "status": "R"}\n{"type": "tick", "t": 0.5, "status": "R"}\n',
            ":3: t 0.5 goes back in time",
        ),
        ('{"type": "frame"}\n', "unknown record type 'frame'"),
        ("", "no tree line"),
    ],
)
def test_bad_tree_logs_name_the_file_and_line(tmp_path, text, message):
    path = tmp_path / "bad.tree.jsonl"
    path.write_text(text)
    with pytest.raises(ReplayError) as error:
        load_tree_log(path)
    assert message in str(error.value)
    assert str(path) in str(error.value)


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=150)
@given(st.binary(max_size=400))
def test_fuzzed_tree_logs_raise_only_replay_errors(tmp_path, data):
    path = tmp_path / "fuzz.tree.jsonl"
    header = b'{"type":"tree","version":1,"rows":[{"id":"a","name":"x","depth":0}]}\n'
    for content in (data, header + data):
        path.write_bytes(content)
        try:
            load_tree_log(path)
        except ReplayError:
            pass


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=100)
@given(
    st.lists(
        st.dictionaries(
            st.sampled_from(["type", "t", "status", "q", "gripper", "version", "rows"]),
            st.none()
            | st.integers()
            | st.floats()
            | st.text(max_size=3)
            | st.lists(st.floats(), max_size=4),
        ),
        max_size=6,
    )
)
def test_fuzzed_records_raise_only_replay_errors(tmp_path, records):
    path = tmp_path / "fuzz.tree.jsonl"
    header = {"type": "tree", "version": 1, "rows": [{"id": "a", "name": "x", "depth": 0}]}
    path.write_text("\n".join(json.dumps(r) for r in [header, *records]))
    try:
        load_tree_log(path)
    except ReplayError:
        pass


class FakeClock:
    def __init__(self):
        self.now = 100.0
        self.slept = 0.0

    def __call__(self):
        return self.now

    def sleep(self, s):
        self.now += s
        self.slept += s


def _telemetry(path, n=200):
    from arborist.drivers.status import Status
    from arborist.drivers.telemetry import TelemetryRecorder

    recorder = TelemetryRecorder(path)
    for k in range(n):
        q = np.array([0.002 * k, 0.5, 0.0])
        status = Status(q, np.zeros(3), np.zeros(3), 0.01 * k, 1.0 - k / n, 0, False)
        recorder.record(q, status)
    recorder.close()


def test_replay_follows_the_recorded_clock_at_the_chosen_speed(tmp_path):
    files = run_files(tmp_path / "sort-0.json")
    _telemetry(files.telemetry)  # 2 s of robot time
    _record(files.tree)
    recording = load_recording(tmp_path / "sort-0")
    assert recording.end_s == pytest.approx(1.99)
    clock = FakeClock()
    sink = RecordingSink()
    with LiveView(sink_factory=lambda: sink) as view:
        stats = play(recording, view, speed=4.0, clock=clock, sleep=clock.sleep)
        view.flush()
        np.testing.assert_allclose(view.scene._q, recording.q_rad[-1])
        assert set(view.scene.statuses.values()) == {"SUCCESS"}
    assert clock.slept == pytest.approx(1.99 / 4.0, abs=1.0 / 60 + 1e-9)
    assert 0 < stats.frames <= 1.99 / 4.0 * 60 + 2


def test_replay_without_telemetry_uses_the_tree_logs_arm_angles(tmp_path):
    _record(tmp_path / "r.tree.jsonl")
    recording = load_recording(tree=tmp_path / "r.tree.jsonl")
    clock = FakeClock()
    sink = RecordingSink()
    with LiveView(sink_factory=lambda: sink) as view:
        play(recording, view, start_s=0.1, end_s=0.2, clock=clock, sleep=clock.sleep)
        view.flush()
        np.testing.assert_allclose(view.scene._q, [0.2, 0.5, 0.0])


def test_nothing_to_replay_is_a_clear_error(tmp_path):
    with pytest.raises(ReplayError, match="nothing to replay"):
        load_recording(tmp_path / "missing-run")


def test_bad_speed_is_rejected(tmp_path):
    _record(tmp_path / "r.tree.jsonl")
    recording = load_recording(tree=tmp_path / "r.tree.jsonl")
    with pytest.raises(ValueError, match="speed"):
        play(recording, object(), speed=0.0)


def test_run_file_names_come_from_the_report():
    files = run_files("runs/sort-3.json")
    assert files.recording == Path("runs/sort-3.mcap")
    assert files.telemetry == Path("runs/sort-3.telemetry.csv")
    assert run_files("runs/sort-3.mcap").report == Path("runs/sort-3.json")
    assert run_files("runs/sort-3").tree == run_files("runs/sort-3.tree.jsonl").tree


def _cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "arborist", "replay", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=60,
    )


def test_cli_replays_a_run_in_a_real_meshcat_scene(tmp_path):
    _record(tmp_path / "sort-0.tree.jsonl", ticks=6)
    result = _cli("sort-0", "--no-wait", "--speed", "20", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "live view: http://127.0.0.1:" in result.stdout
    assert "replayed 0.50 s of robot time" in result.stdout


def test_cli_reports_a_bad_recording_without_a_traceback(tmp_path):
    (tmp_path / "x.tree.jsonl").write_text("{}\n")
    result = _cli("--tree", "x.tree.jsonl", "--no-wait", cwd=tmp_path)
    assert result.returncode == 2
    assert "x.tree.jsonl:1: unknown record type None" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(("option", "value"), [("--speed", "inf"), ("--speed", "0"),
                                               ("--from", "nan"), ("--to", "-inf")])  # fmt: skip
def test_cli_refuses_a_speed_or_time_before_the_view_opens(tmp_path, option, value):
    _record(tmp_path / "sort-0.tree.jsonl", ticks=6)
    result = _cli("sort-0", "--no-wait", f"{option}={value}", cwd=tmp_path)
    assert result.returncode == 2 and f"argument {option}: must be" in result.stderr
    assert "live view" not in result.stdout


def test_cli_refuses_a_view_host_setting_it_cannot_listen_on(tmp_path, monkeypatch):
    _record(tmp_path / "sort-0.tree.jsonl", ticks=6)
    monkeypatch.setenv("ARBORIST_VIEW_HOST", "203.0.113.7")  # another machine's (TEST-NET-3)
    result = _cli("sort-0", "--no-wait", cwd=tmp_path)
    assert result.returncode == 2
    assert "the setting ARBORIST_VIEW_HOST: this machine cannot listen on" in result.stderr
    assert "live view" not in result.stdout


def test_a_recorded_mission_run_replays(tmp_path):
    import arborist.mission.run as run

    mission = Path(__file__).resolve().parents[1] / "missions" / "examples" / "sort_shaped.yaml"
    report = tmp_path / "runs" / "sort-1.json"
    result = run.run_mission(mission, device="mock", report_path=report, record=True)
    assert result.outcome != "invalid", result.issues
    assert result.outcome == "success", result.reason
    assert run_files(report).recording.is_file() and not run_files(report).tree.exists()
    recording = load_recording(report)
    assert recording.tree is not None and len(recording.tree.time_s) > 1
    assert len(recording.robot_time_s) > result.report.ticks  # every exchange, not every tick
    layout, statuses = recording.tree.statuses_at(len(recording.tree.time_s) - 1)
    assert statuses[layout.rows[0].id] == "SUCCESS"  # the root, at the end
    clock = FakeClock()
    sink = RecordingSink()
    with LiveView(sink_factory=lambda: sink) as view:
        play(recording, view, speed=50.0, clock=clock, sleep=clock.sleep)
        view.flush()
        assert view.scene.statuses[layout.rows[0].id] == "SUCCESS"
        np.testing.assert_allclose(view.scene._q, recording.q_rad[-1])


def test_cli_refuses_a_recording_with_nothing_to_play(tmp_path):
    from arborist.recording.recorder import RunRecorder

    recorder = RunRecorder(tmp_path / "empty.mcap")
    recorder.write_inputs(type("M", (), {"name": "m"})(), device="mock", seed=0)
    recorder.close()

    result = _cli("empty.mcap", "--no-wait", cwd=tmp_path)
    assert result.returncode == 2
    assert "nothing to play" in result.stderr and "Traceback" not in result.stderr
