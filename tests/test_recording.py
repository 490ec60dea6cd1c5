"""The run recording (MCAP): every channel against the run, a killed run, export and plot."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arborist.drivers.telemetry import COLUMNS, load_telemetry
from arborist.mission import run_mission
from arborist.recording import channels as ch
from arborist.recording.export import export_csv
from arborist.recording.files import run_files
from arborist.recording.reader import RecordingError, load_run

ROOT = Path(__file__).resolve().parents[1]
SORT = ROOT / "missions" / "sort.yaml"
TRACK = ROOT / "missions" / "track.yaml"
SORT_CHANNELS = {spec.topic for spec in ch.CHANNELS} - {ch.TRACKS.topic}
"""What the sort mission records: every channel but the tracks (it has no `track` node)."""


@pytest.fixture(scope="module")
def sort_run(tmp_path_factory):
    """The sort mission on the simulator, recorded (once for the module)."""
    report = tmp_path_factory.mktemp("run") / "sort-0.json"
    result = run_mission(SORT, device="sim", seed=0, report_path=report, record=True)
    assert result.outcome == "success", result.reason
    return result


def _messages(path: Path) -> dict[str, list]:
    """Every message by topic through the mcap library's own reader (schema, channel, message)."""
    from mcap.reader import make_reader

    out: dict[str, list] = {}
    with path.open("rb") as file:
        reader = make_reader(file)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((schema, channel, message))
    return out


def test_every_channel_has_its_schema_and_matches_the_run(sort_run):
    import jsonschema

    files = run_files(sort_run.report_path)
    by_topic = _messages(files.recording)
    report = json.loads(files.report.read_text())
    assert set(by_topic) == SORT_CHANNELS
    for topic, items in by_topic.items():
        spec = ch.BY_TOPIC[topic]
        schema, channel, _ = items[0]
        times = [m.log_time for _, _, m in items]
        assert times == sorted(times), f"{topic} is not in time order"
        if topic == ch.JOINT_STATE.topic:
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            continue  # decoded by the ROS 2 decoder below
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        assert json.loads(schema.data) == spec.schema()
        validator = jsonschema.Draft202012Validator(spec.schema())
        for _, _, message in items[:: max(1, len(items) // 50)]:
            validator.validate(json.loads(message.data))
    one = {topic: len(items) for topic, items in by_topic.items()}
    assert one["/run/inputs"] == one["/tree/layout"] == one["/run/report"] == 1
    inputs = json.loads(by_topic["/run/inputs"][0][2].data)
    assert inputs["device"] == "sim" and inputs["seed"] == 0
    world = inputs["files"]["world"]
    assert Path(world["path"]).is_file() and len(world["sha256"]) == 64
    recorded = json.loads(by_topic["/run/report"][0][2].data)
    assert recorded["outcome"] == report["outcome"] == "success"
    assert recorded["ticks"] == report["ticks"] and recorded["objects"] == report["objects"]
    # Joint states: every exchange (a 5 ms poll: more than one per 10 ms tick), in order, read
    # by the ROS 2 CDR decoder of the mcap project (what Foxglove and PlotJuggler do) from the
    # definition in the file alone.
    from mcap_ros2.decoder import DecoderFactory

    schema, channel, _ = by_topic["/arm/joint_state"][0]
    decode = DecoderFactory().decoder_for(channel.message_encoding, schema)
    states = [decode(m.data) for _, _, m in by_topic["/arm/joint_state"]]
    assert len(states) >= 2 * report["ticks"] - 10
    # They span the tree's run, `duration_s` of robot time from its first tick: on a board that
    # had to be homed at power-up first (a fresh state folder) that tick is a second in.
    started_s = json.loads(by_topic["/tree/status"][0][2].data)["t_s"]
    assert states[-1].t_s - started_s == pytest.approx(report["duration_s"], abs=0.02)
    assert [m.log_time for _, _, m in by_topic["/arm/joint_state"]][-1] == round(
        states[-1].t_s * 1e9
    )
    # ... and they are what arborist's own reader gives, field by field
    telemetry = load_run(sort_run.report_path).telemetry
    assert len(telemetry) == len(states)
    for k in range(0, len(states), 97):
        s = states[k]
        assert telemetry.time_s[k] == s.t_s and telemetry.gripper_opening[k] == s.gripper_opening
        assert telemetry.q_rad[k].tolist() == list(s.q_rad)
        assert telemetry.qd_rad_s[k].tolist() == list(s.qd_rad_s)
        assert telemetry.torque_nm[k].tolist() == list(s.torque_nm)
        assert np.array_equal(telemetry.setpoint_rad[k], s.setpoint_rad, equal_nan=True)
        assert telemetry.flags[k] == s.flags
    assert np.isfinite(states[-1].setpoint_rad).all()  # the setpoint in force at the end
    # Object events: one per report stage, and the poses of the objects over time.
    events = [json.loads(m.data) for _, _, m in by_topic["/objects/events"]]
    stages = sum(len([k for k in o if k in ("detected", "measured", "decided", "done")])
                 for o in report["objects"])  # fmt: skip
    failures = sum(len(o["failures"]) for o in report["objects"])
    assert len(events) == stages + failures
    moved = [json.loads(m.data) for _, _, m in by_topic["/world/objects"]]
    held = [o for m in moved for o in m["objects"] if o["held"]]
    assert len(moved) > 10 and held  # objects ride in the gripper, then rest in their bins


def test_the_track_skill_records_its_tracks_at_each_frame(tmp_path):
    import jsonschema

    result = run_mission(TRACK, device="sim", seed=0, report_path=tmp_path / "t.json", record=True)
    assert result.outcome == "success", result.reason
    log = load_run(result.report_path)
    tracks = log.tracks
    assert len(tracks) >= 10 * 10  # ten seconds of 20 Hz frames, less the catch-up
    times = [t for t, _ in tracks]
    run = result.report  # times are the robot's clock; the run spans start_s .. + duration_s
    assert times == sorted(times) and run.start_s <= times[0]
    assert times[-1] <= run.start_s + run.duration_s
    validator = jsonschema.Draft202012Validator(ch.TRACKS.schema())
    for t, items in tracks[::25]:
        validator.validate({"t_s": t, "tracks": items})
    # The yellow object keeps one id while it slides, and its track moves.
    yellow = [next(k for k in items if k["colour"] == "yellow") for _, items in tracks if items]
    assert len({k["id"] for k in yellow}) == 1
    path = np.asarray([k["position_m"] for k in yellow])
    assert float(np.ptp(path, axis=0).max()) > 0.02  # m: the tray carries it
    assert any(np.hypot(*k["velocity_m_s"]) > 0.005 for k in yellow)


def test_tree_status_carries_only_changes_and_ends_with_the_root(sort_run):
    log = load_run(sort_run.report_path)
    names = [n["name"] for n in log.layout]
    assert names[0] == "Sort the table" and len(names) == len(sort_run.report.node_status_counts)
    assert len(log.tree_events) < sort_run.report.ticks  # changes, not a line per tick
    last = log.tree_events[-1]
    assert (last.node, last.status, last.tick) == (0, "SUCCESS", sort_run.report.ticks)
    # Each object's cycle shows up: 'place' ends SUCCESS once per object, with that object.
    placed = [e for e in log.tree_events if names[e.node] == "place" and e.status == "SUCCESS"]
    assert len(placed) == len(sort_run.report.objects)
    assert [obj for _, obj in log.current_object if obj][:2] == ["obj-1", "obj-2"]


def test_export_writes_the_telemetry_columns_and_the_tree_events(sort_run, tmp_path):
    log = load_run(sort_run.report_path)
    telemetry, tree, objects = export_csv(log, tmp_path / "csv")
    data = load_telemetry(telemetry)
    assert telemetry.read_text().splitlines()[0] == ",".join(COLUMNS)
    np.testing.assert_allclose(data.q_rad, log.telemetry.q_rad)
    assert len(tree.read_text().splitlines()) == len(log.tree_events) + 1
    assert "place" in tree.read_text() and "obj-6" in tree.read_text()
    assert len(objects.read_text().splitlines()) == len(log.object_events) + 1


def test_plot_has_every_panel_and_none_is_blank(sort_run, tmp_path):
    import matplotlib.image

    from arborist.recording.plot import PANELS, plot_run

    result = plot_run(load_run(sort_run.report_path), tmp_path / "run.png")
    image = matplotlib.image.imread(result.path)[..., :3]
    assert image.shape[:2] == (result.height_px, result.width_px)
    assert result.width_px >= 1000 and result.height_px >= 900
    assert set(result.panels) == set(PANELS)
    for name, (x0, y0, x1, y1) in result.panels.items():
        panel = image[y0 + 3 : y1 - 3, x0 + 3 : x1 - 3]
        assert panel.size, name
        coloured = np.ptp(panel, axis=2) > 0.15  # drawn in colour, not only grey lines
        assert coloured.mean() > 0.01, f"panel {name} looks blank"


def test_the_cli_exports_and_plots_and_refuses_an_empty_recording(sort_run, tmp_path):
    run = [sys.executable, "-m", "arborist"]
    out = subprocess.run([*run, "export", str(sort_run.report_path), "--csv", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "telemetry.csv").is_file()
    out = subprocess.run([*run, "export", str(sort_run.report_path), "--csv",
                          str(tmp_path / "telemetry.csv")], capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert out.returncode == 2 and "is a file; give a folder" in out.stderr
    _empty_recording(tmp_path / "empty.mcap")
    for command in (["export", "--csv", str(tmp_path / "x")], ["plot"]):
        out = subprocess.run([*run, command[0], str(tmp_path / "empty.mcap"), *command[1:]],
                             capture_output=True, text=True, timeout=120)  # fmt: skip
        assert out.returncode == 2 and "holds nothing" in out.stderr, out.stderr
        assert "Traceback" not in out.stderr
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    out = subprocess.run([*run, "plot", str(tmp_path / "junk.mcap")],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert out.returncode == 2 and "not an MCAP file" in out.stderr
    for output in (tmp_path, tmp_path / "plain-name"):  # a folder; a name without .png
        out = subprocess.run([*run, "plot", str(sort_run.report_path), "--output", str(output)],
                             capture_output=True, text=True, timeout=120)  # fmt: skip
        if output.is_dir():
            assert out.returncode == 2 and "Is a directory" in out.stderr, out.stderr
        else:  # written where asked, as a PNG (matplotlib would have added .png)
            assert out.returncode == 0 and output.read_bytes().startswith(b"\x89PNG")


KILLED = """
import sys
from arborist.mission import run_mission
print("started", flush=True)
run_mission(sys.argv[1], device="sim", seed=0, report_path=sys.argv[2], record=True,
            realtime=True)
"""


def test_a_sigkilled_run_leaves_a_recording_readable_to_near_its_end(tmp_path):
    report = tmp_path / "killed.json"
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED, str(SORT), str(report)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout.readline().strip() == "started"
        recording = run_files(report).recording
        deadline = time.monotonic() + 60
        while not (recording.is_file() and recording.stat().st_size > 20_000):
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "the run recorded nothing"
            time.sleep(0.05)
        time.sleep(2.0)  # a few seconds of a real-time run
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    log = load_run(recording)
    assert not log.complete and log.report is None
    # The run was killed about 2 s after 20 kB were on disk; at most one chunk (0.5 s) is lost.
    assert len(log.telemetry) > 100 and log.end_s > 1.0
    assert np.all(np.diff(log.telemetry.time_s) >= 0) and log.layout and log.tree_events
    from arborist.view import load_recording

    assert not load_recording(report).empty
    export_csv(log, tmp_path / "csv")
    assert len(load_telemetry(tmp_path / "csv" / "telemetry.csv")) == len(log.telemetry)


def test_truncated_and_mutated_files_read_or_fail_cleanly(sort_run, tmp_path):
    data = run_files(sort_run.report_path).recording.read_bytes()
    whole = load_run(sort_run.report_path)
    path = tmp_path / "cut.mcap"
    for size in (len(data) // 3, len(data) // 2, len(data) - 100):
        path.write_bytes(data[:size])
        log = load_run(path)
        assert not log.complete and len(log.telemetry) <= len(whole.telemetry)
    with pytest.raises(RecordingError, match="not an MCAP file"):
        path.write_bytes(b"\x00" * 100)
        load_run(path)
    with pytest.raises(RecordingError, match="cannot read"):
        load_run(tmp_path / "missing.mcap")


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=60,
          deadline=None)  # fmt: skip
@given(st.integers(min_value=0, max_value=2**31), st.binary(min_size=1, max_size=8))
def test_fuzzed_recordings_give_a_log_or_a_recording_error(tmp_path, sort_run, where, junk):
    data = bytearray(run_files(sort_run.report_path).recording.read_bytes()[:60_000])
    at = where % len(data)
    data[at : at + len(junk)] = junk
    path = tmp_path / "fuzz.mcap"
    path.write_bytes(bytes(data))
    try:
        load_run(path)
    except RecordingError:
        pass


def test_old_runs_without_a_recording_are_named_in_the_error(tmp_path):
    with pytest.raises(RecordingError, match="cannot read"):
        load_run(tmp_path / "sort-0.json")
    assert os.path.basename(run_files(tmp_path / "sort-0.json").recording) == "sort-0.mcap"


def _empty_recording(path: Path) -> None:
    """A recording with its inputs and nothing else (a run that never got going)."""
    from arborist.recording.recorder import RunRecorder

    recorder = RunRecorder(path)
    recorder.write_inputs(type("M", (), {"name": "m"})(), device="mock", seed=0)
    recorder.close()


def test_the_documented_foxglove_layout_is_the_one_the_code_builds():
    from arborist.recording.layout import run_layout

    layout = json.loads((ROOT / "docs" / "foxglove-layout.json").read_text())
    assert layout == run_layout(), "regenerate: python -m arborist.recording.layout"
    text = json.dumps(layout)
    for spec in (ch.JOINT_STATE, ch.TREE_STATUS, ch.TREE_OBJECT):
        assert spec.topic in text
    for field in ("q_rad", "setpoint_rad", "qd_rad_s", "torque_nm", "gripper_opening"):
        assert field in ch.JOINT_STATE.properties and f".{field}" in text
