"""The pieces wired together: one MissionRun for run_mission and the harness, `arborist run`
recording what `arborist replay` plays, the skills publishing to the live view, and the gain
schedule following the payload."""

from __future__ import annotations

import json

import numpy as np
import pytest
from py_trees.common import Status
from test_mission_support import ROOT, generic_registry, patch_entry_points, write

from arborist.cli import main
from arborist.cli.mission import view_wanted
from arborist.mission import MissionRun, run_mission, validate_mission
from arborist.recording.reader import load_run
from arborist.robot import Gains, GainScheduleEntry, builtin_robot_path
from arborist.testing import MissionHarness
from arborist.tuning import write_schedule
from arborist.view import LiveView, load_recording, play, run_files
from arborist.view.backend import RecordingSink
from arborist.view.scene import ROOT as SCENE

MISSIONS = ROOT / "missions"
SORT = MISSIONS / "sort.yaml"
SORT_SHAPED = MISSIONS / "examples" / "sort_shaped.yaml"


@pytest.fixture(scope="module")
def registry():
    return generic_registry()


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t

    def sleep(self, seconds):
        self.t += max(0.0, seconds)


# ---------------------------------------------------------------- the CLI records, replay plays
def test_a_cli_run_writes_report_and_recording_that_replay_loads(tmp_path, monkeypatch, capsys):
    patch_entry_points(monkeypatch)
    report = tmp_path / "runs" / "sort-2.json"
    code = main(["run", str(SORT), "--device", "mock", "--seed", "2", "--report", str(report)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "live view:" not in out  # under pytest (ARBORIST_NO_VIEW) no server is started
    assert f"replay: arborist replay {report}" in out
    files = run_files(report)
    data = json.loads(files.report.read_text())
    assert data["outcome"] == "success"
    assert files.recording.is_file() and not files.telemetry.exists() and not files.tree.exists()
    recording = load_recording(report)
    assert recording.tree is not None and 1 < len(recording.tree.time_s) < data["ticks"]
    assert len(recording.robot_time_s) > data["ticks"]  # telemetry: every exchange
    assert recording.end_s == pytest.approx(data["duration_s"], abs=0.05)
    layout, statuses = recording.tree.statuses_at(len(recording.tree.time_s) - 1)
    assert statuses[layout.rows[0].id] == "SUCCESS"
    clock = FakeClock()
    sink = RecordingSink()
    with LiveView(sink_factory=lambda: sink) as view:
        stats = play(recording, view, speed=100.0, clock=clock, sleep=clock.sleep)
        view.flush()
        assert view.scene.statuses[layout.rows[0].id] == "SUCCESS"
    assert stats.recorded_s == pytest.approx(recording.end_s - recording.start_s, abs=1e-6)
    assert f"{SCENE}/arm/frame_3" in sink.transforms


def test_the_cli_opens_a_live_view_that_never_waits_for_a_browser(tmp_path, monkeypatch, capsys):
    patch_entry_points(monkeypatch)
    monkeypatch.setenv("ARBORIST_NO_VIEW", "0")
    report = tmp_path / "sort-shaped.json"
    assert main(["run", str(SORT_SHAPED), "--report", str(report)]) == 0
    out = capsys.readouterr().out
    assert "live view: http://127.0.0.1:" in out
    assert run_files(report).recording.is_file()


@pytest.mark.parametrize(
    ("flag", "env", "wanted"),
    [(True, None, True), (False, None, False), (True, "1", False), (True, "0", True),
     (True, "", True), (True, "yes", False), (False, "0", False)],
)  # fmt: skip
def test_view_wanted_follows_no_view_and_the_environment(monkeypatch, flag, env, wanted):
    if env is None:
        monkeypatch.delenv("ARBORIST_NO_VIEW", raising=False)
    else:
        monkeypatch.setenv("ARBORIST_NO_VIEW", env)
    assert view_wanted(flag) is wanted


# ---------------------------------------------------------------- the skills publish to the view
def test_skills_publish_camera_detections_world_and_tool_paths(tmp_path, registry):
    sink = RecordingSink()
    view = LiveView(sink_factory=lambda: sink)
    view.start()
    published = []
    for kind in ("publish_camera", "publish_detections", "publish_trajectory"):
        original = getattr(view, kind)

        def spy(value, _original=original, _kind=kind):
            if _kind == "publish_detections":
                value = list(value)  # detect hands over a generator
            published.append((_kind, value))
            _original(value)

        setattr(view, kind, spy)
    seen = {}

    def observer(snapshot):
        seen.setdefault("view", snapshot.root.children[0].context.view)
        seen.setdefault("root", snapshot.root)

    result = run_mission(
        SORT, device="mock", seed=1, registry=registry, report_path=tmp_path / "r.json",
        observers=[view, observer],
    )  # fmt: skip
    assert result.outcome == "success", result.reason
    assert seen["view"] is view  # context.view is the run's LiveView
    kinds = [k for k, _ in published]
    assert kinds.count("publish_camera") == 1
    detections = next(v for k, v in published if k == "publish_detections")
    colours = sorted(d.colour for d in detections)
    assert colours == sorted(o["detected"]["colour"] for o in result.report.objects.values())
    paths = [v for k, v in published if k == "publish_trajectory"]
    # approach and place for every object, plus the homing moves
    assert len(paths) >= 2 * len(result.report.objects)
    for path in paths:
        points = np.asarray(path)
        assert points.ndim == 2 and points.shape[1] == 3 and len(points) >= 2
        assert np.isfinite(points).all()
        assert np.linalg.norm(points, axis=1).max() < 0.6  # within the arm's reach, m
    bins = {b["done"]["bin"] for b in result.report.objects.values()}
    assert bins and None not in bins
    assert sink.closed
    # the run closes its view before the robot, so the last tick's statuses are drawn
    assert view.scene.statuses[str(seen["root"].id)] == "SUCCESS"
    assert f"{SCENE}/camera/frustum" in sink.objects
    assert any(p.startswith(f"{SCENE}/camera/detections/") for p in sink.objects)
    assert f"{SCENE}/trajectory" in sink.objects
    assert any(p.startswith(f"{SCENE}/world/objects/") for p in sink.objects)


def test_without_a_view_the_context_has_none_and_skills_publish_nothing(tmp_path, registry):
    seen = []
    result = run_mission(
        SORT_SHAPED, registry=registry, report_path=tmp_path / "r.json",
        observers=[lambda s: seen.append(s.root.children[0].context.view)],
    )  # fmt: skip
    assert result.outcome == "success"
    assert seen and set(seen) == {None}
    assert not run_files(tmp_path / "r.json").tree.exists()  # library runs record only if asked


# ---------------------------------------------------------------- MissionRun step by step
def test_mission_run_step_by_step_matches_run_mission(tmp_path, registry):
    mission, issues = validate_mission(SORT_SHAPED, registry)
    assert issues == []
    with MissionRun(mission, seed=3, report_path=tmp_path / "step.json", record=True) as run:
        run.start()
        status = run.tick()
        while run.verdict(status) is None:
            run.robot.sleep(run.period_s)
            status = run.tick()
        stepped = run.finish(*run.verdict(status))
    whole = run_mission(SORT_SHAPED, seed=3, registry=registry, report_path=tmp_path / "w.json")
    assert stepped.outcome == whole.outcome == "success"
    assert stepped.report.ticks == whole.report.ticks
    assert stepped.report.duration_s == pytest.approx(whole.report.duration_s, abs=1e-9)
    assert json.loads((tmp_path / "step.json").read_text())["outcome"] == "success"
    log = load_run(tmp_path / "step.json")
    assert log.tree_events[-1].tick == stepped.report.ticks  # the root's success, last tick
    assert log.tree_events[-1].status == "SUCCESS" and log.tree_events[-1].node == 0
    assert run.finish("failure", "again") is not None and run.outcome == "success"  # idempotent


def test_an_exception_inside_the_with_block_holds_the_arm_and_writes_the_report(tmp_path, registry):
    mission, _ = validate_mission(SORT_SHAPED, registry)
    run = MissionRun(mission, report_path=tmp_path / "r.json")
    with pytest.raises(ZeroDivisionError), run:
        run.start()
        run.tick()
        raise ZeroDivisionError("a test's own bug")
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["outcome"] == "error" and report["reason"].startswith("ZeroDivisionError")
    assert [c.name for c in run.robot.commands][-1] == "stop"
    with pytest.raises(RuntimeError, match="already ended"):
        run.tick()


def test_recording_needs_a_report_path(registry):
    mission, _ = validate_mission(SORT_SHAPED, registry)
    with pytest.raises(ValueError, match="need a report_path"):
        MissionRun(mission, record=True)
    with pytest.raises(ValueError, match="need a report_path"):
        MissionRun(mission, view=True)


def test_the_harness_fails_cleanly_when_a_section_cannot_be_built(tmp_path, registry):
    plugin = """
from arborist.mission import Section

def build(value, context):
    raise RuntimeError("the feeder is jammed")

FEEDER = Section("feeder", "a broken section", build=build)
"""
    write(tmp_path, "plugins/feeder.py", plugin)
    mission = write(
        tmp_path, "m.yaml", "plugins: plugins\ndevice: mock\nfeeder: 1\ntree: succeed\n"
    )
    with pytest.raises(RuntimeError, match="jammed"):
        MissionHarness(mission, registry=registry, report_path=tmp_path / "h.json")
    report = json.loads((tmp_path / "h.json").read_text())
    assert report["outcome"] == "error" and "jammed" in report["reason"]


# ---------------------------------------------------------------- the gain schedule by payload
ENTRIES = (
    GainScheduleEntry("empty", 0.0, (Gains(60, 100, 3), Gains(61, 101, 3.1), Gains(40, 60, 2))),
    GainScheduleEntry("light", 100.0, (Gains(65, 105, 3), Gains(70, 110, 3.2), Gains(45, 65, 2))),
    GainScheduleEntry("heavy", 1000.0, (Gains(70, 110, 3), Gains(80, 120, 3.5), Gains(50, 70, 3))),
)
KP = {entry.payload_class: [g.kp for g in entry.gains] for entry in ENTRIES}


def _scheduled_sort(tmp_path):
    """missions/sort.yaml with a robot description that has ENTRIES as its gain schedule."""
    write_schedule(builtin_robot_path(), ENTRIES, tmp_path / "arm.yaml")
    text = SORT.read_text()
    for folder in ("worlds/", "cameras/"):
        text = text.replace(f" {folder}", f" {MISSIONS}/{folder}")
    return write(tmp_path, "sort.yaml", text.replace("device: sim", "robot: arm.yaml\ndevice: sim"))


def test_weigh_sends_the_payload_gains_and_place_the_empty_ones(tmp_path, registry):
    mission = _scheduled_sort(tmp_path)
    with MissionHarness(mission, device="mock", seed=1, registry=registry) as h:
        h.run_until_done(timeout_s=240)
        h.assert_outcome("success")
        objects = list(h.report.objects.values())
        sent = [c.args["kp"] for c in h.commands("set_gains")]
        expected = []
        for record in objects:
            mass_g = record["measured"]["mass_g"]
            payload = "light" if mass_g <= 100.0 else "heavy"
            assert record["gains"] == payload
            expected += [KP[payload], KP["empty"]]
        assert objects
        np.testing.assert_allclose(np.array(sent), np.array(expected))
        # payload gains while holding (after a close), the empty ones after the release
        gripper = None
        for command in h.commands():
            if command.name in ("open_gripper", "close_gripper"):
                gripper = command.name
            elif command.name == "set_gains":
                empty = np.allclose(command.args["kp"], KP["empty"])
                assert gripper == ("open_gripper" if empty else "close_gripper")


def test_without_a_schedule_no_gains_are_sent(tmp_path, registry):
    with MissionHarness(SORT, device="mock", seed=1, registry=registry) as h:
        h.run_until_done(timeout_s=240)
        h.assert_outcome("success")
        assert h.commands("set_gains") == []
        assert {r["gains"] for r in h.report.objects.values()} == {"default"}


def test_a_payload_no_entry_covers_fails_weigh_and_sends_nothing(tmp_path, registry):
    write_schedule(builtin_robot_path(), ENTRIES[:1], tmp_path / "arm.yaml")  # empty only
    text = SORT.read_text()
    for folder in ("worlds/", "cameras/"):
        text = text.replace(f" {folder}", f" {MISSIONS}/{folder}")
    mission = write(
        tmp_path, "sort.yaml", text.replace("device: sim", "robot: arm.yaml\ndevice: sim")
    )
    with MissionHarness(mission, device="mock", seed=1, registry=registry) as h:
        h.run_for(60.0)
        assert h.commands("set_gains") == []
        failures = [f for r in h.report.objects.values() for f in r["failures"]]
        weighing = [f for f in failures if f["node"] == "weigh"]
        assert weighing and all("no gains for this payload" in f["reason"] for f in weighing)
        assert Status.FAILURE in h.statuses("weigh")


def test_a_run_that_cannot_connect_leaves_no_earlier_recordings_beside_its_report(
    tmp_path, registry
):
    report = tmp_path / "runs" / "sort-0.json"
    files = run_files(report)
    report.parent.mkdir()
    files.tree.write_text('{"tick": 1}\n')  # left by an earlier run at the same path
    files.telemetry.write_text("time_s\n0.0\n")

    def unplugged(device, mission, seed, realtime):
        from arborist.drivers import DeviceNotFound

        raise DeviceNotFound("no HID device 3742:0007 found")

    result = run_mission(
        SORT_SHAPED, device="hid", report_path=report, record=True, registry=registry,
        connect=unplugged,
    )  # fmt: skip
    assert result.outcome == "error" and "DeviceNotFound" in result.reason
    assert report.is_file()
    assert not files.tree.exists() and not files.telemetry.exists()
    log = load_run(files.recording)  # this run's own recording: its inputs and its report
    assert log.complete and log.inputs["device"] == "hid" and log.empty
    assert log.report["outcome"] == "error"
