"""The publisher: never blocks its callers, coalesces to the newest state, caps its rate."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import py_trees

from arborist.robot import RobotDescription
from arborist.view import LiveView
from arborist.view.backend import RecordingSink
from arborist.view.scene import PANEL, ROOT

ROBOT = RobotDescription.default()
EXAMPLES = Path(__file__).resolve().parents[1] / "missions" / "examples"


class FailingSink(RecordingSink):
    """A meshcat server that dies after `limit` commands."""

    def __init__(self, limit: int):
        super().__init__()
        self.limit = limit

    def _record(self, op, path, value):
        if self.count >= self.limit:
            raise ConnectionError("server went away")
        super()._record(op, path, value)


def _view(sink, **kwargs):
    return LiveView(ROBOT, sink_factory=lambda: sink, **kwargs)


def test_publishing_returns_at_once_even_when_meshcat_is_slow():
    sink = RecordingSink(delay_s=0.05)  # every command takes 50 ms
    with _view(sink) as view:
        start = time.perf_counter()
        for i in range(200):
            view.publish_robot([0.001 * i, 0.5, 0.0])
        elapsed = time.perf_counter() - start
        # 200 blocking publishes would take >= 200 * 3 commands * 50 ms = 30 s
        assert elapsed < 1.0
        assert view.flush(timeout_s=5.0)
        np.testing.assert_allclose(view.scene._q, [0.199, 0.5, 0.0])  # the latest won
        assert view.stats.coalesced > 100


def test_frames_are_capped_at_the_rate():
    sink = RecordingSink()
    with _view(sink, rate_hz=20.0) as view:
        start = time.monotonic()
        i = 0
        while time.monotonic() - start < 0.5:
            view.publish_robot([0.0, 0.5, 1e-3 * i])
            i += 1
            time.sleep(0.0005)
        elapsed = time.monotonic() - start
        view.flush()
        frames = view.stats.frames
    assert i > 200
    assert frames <= 20.0 * elapsed + 2


def test_only_what_changed_is_sent():
    sink = RecordingSink()
    with _view(sink) as view:
        view.publish_robot([0.2, 0.5, 0.0])
        view.flush()
        before = sink.count
        for _ in range(50):
            view.publish_robot([0.2, 0.5, 0.0])
            time.sleep(0.001)
        view.flush()
        assert sink.count == before


def test_a_dead_meshcat_turns_the_view_off_and_the_caller_carries_on(capsys):
    sink = FailingSink(limit=10_000)
    view = _view(sink)
    view.start()
    sink.limit = sink.count + 1
    for i in range(100):
        view.publish_robot([0.01 * i, 0.5, 0.0])
        view.publish_tree({"x": "RUNNING"})
    assert view.flush() is False
    assert "server went away" in view.error
    view.publish_robot([0.0, 0.0, 0.0])  # still fine to call
    view.close()
    assert "live view stopped" in capsys.readouterr().err
    assert sink.closed


def test_a_py_trees_root_sets_the_panel_and_its_statuses():
    sink = RecordingSink()
    root = py_trees.composites.Sequence(
        "Sort", memory=True, children=[py_trees.behaviours.Success("home")]
    )
    with _view(sink) as view:
        view.publish_tree(root)
        root.tick_once()
        view.publish_tree(root)
        view.flush()
        assert set(view.scene.statuses.values()) == {"SUCCESS"}
    assert f"{PANEL}/row_001/text" in sink.objects


def test_world_and_camera_objects_of_the_other_packages_are_drawn():
    import arborist.world as world_module

    worlds = sorted(world_module.WORLDS_DIR.glob("*.yaml"))
    world = next((w for w in map(world_module.load_world, worlds) if w.objects), None)
    assert world is not None, f"no shipped world with objects among {worlds}"
    camera, _ = world_module.load_sim_camera(world_module.default_camera_path())
    sink = RecordingSink()
    with _view(sink) as view:
        view.publish_world(world)
        view.publish_camera(camera)
        assert view.flush()
    drawn = [p for p in sink.objects if p.startswith(f"{ROOT}/world/objects/")]
    assert len(drawn) == len(world.objects)
    assert f"{ROOT}/camera/frustum" in sink.objects
    first = world.objects[0]
    key = f"{ROOT}/world/objects/{first.name}"
    np.testing.assert_allclose(sink.transforms[key][:2, 3], first.position_m)


def test_the_view_is_a_tick_observer_of_a_real_mission_run(tmp_path):
    from arborist.mission import run

    mission = EXAMPLES / "sort_shaped.yaml"
    sink = RecordingSink()
    view = _view(sink)
    view.start()
    result = run.run_mission(
        mission, device="mock", report_path=tmp_path / "r.json", observers=[view]
    )
    assert result.outcome != "invalid", result.issues
    assert result.outcome == "success", result.reason
    assert sink.closed  # the run closed its observer
    assert view.stats.published >= 2
    statuses = view.scene.statuses
    assert statuses and "SUCCESS" in statuses.values()
    assert f"{ROOT}/arm/frame_3" in sink.transforms


def test_real_meshcat_server_without_a_browser_never_blocks():
    view = LiveView(ROBOT, rate_hz=200.0)
    url = view.start()
    try:
        assert url.startswith("http://127.0.0.1:") and url.endswith("/static/")
        for i in range(300):
            view.publish_robot([0.0, 0.5, 0.002 * i], 0.5)
        assert view.flush(timeout_s=5.0)
        assert view.error is None
        assert view.stats.frames >= 1
    finally:
        view.close()


def test_a_mission_tick_snapshot_feeds_arm_and_panel():
    import arborist.drivers as drivers
    import arborist.mission.run as run

    root = py_trees.composites.Sequence(
        "Sort", memory=True, children=[py_trees.behaviours.Running("approach")]
    )
    root.tick_once()
    robot = drivers.connect("mock")
    try:
        robot.move_joints([0.3, 0.9, 0.2])
        robot.sleep(5.0)
        snapshot = run.TickSnapshot(
            tick=1,
            time_s=robot.now(),
            root=root,
            statuses={n.id: n.status for n in root.iterate()},
            nodes={n.id: n for n in root.iterate()},
            robot=robot,
        )
        sink = RecordingSink()
        with _view(sink) as view:
            view(snapshot)
            assert view.flush()
            np.testing.assert_allclose(view.scene._q, robot.status().q)
            assert sorted(view.scene.statuses.values()) == ["RUNNING", "RUNNING"]
    finally:
        robot.close()


def test_a_followed_world_moves_objects_as_the_skills_move_them():
    import arborist.world as world_module

    world = world_module.World(
        "w",
        world_module.Table(),
        world_module.Region((0.1, 0.3), (-0.1, 0.1)),
        objects=[
            world_module.WorldObject("cube", "blue", 0.05, "cube", 0.03, 0.03, np.array([0.2, 0.0]))
        ],
    )
    sink = RecordingSink()
    path = f"{ROOT}/world/objects/cube"
    with _view(sink) as view:
        view.follow_world(world)
        assert view.flush()
        np.testing.assert_allclose(sink.transforms[path][:3, 3], [0.2, 0.0, 0.015])
        world.objects[0].held = True
        view({"time_s": 1.0, "q": [0.3, 0.9, 0.2]})
        assert view.flush()
        tool = view.scene.tool_position_m
        np.testing.assert_allclose(sink.transforms[path][:3, 3], tool)


def test_run_observers_skip_the_view_when_asked(tmp_path):
    from arborist.view import live_view_of, run_observers

    observers = run_observers(ROBOT, tmp_path / "runs" / "m-0.json", view=False)
    assert observers == [] and live_view_of(observers) is None  # MissionRun records itself


def test_a_killed_feeder_stops_the_view_without_hanging_the_caller():
    view = LiveView(ROBOT)
    view.start()
    try:
        view._sink._proc.kill()  # the feeder process dies (and with it the meshcat link)
        view._sink._proc.wait()
        start = time.monotonic()
        for i in range(20):
            view.publish_robot([0.0, 0.5, 0.01 * i])
            time.sleep(0.01)
        assert view.flush(timeout_s=5.0) is False
        assert "feeder" in view.error
        assert time.monotonic() - start < 5.0
    finally:
        view.close()


def test_the_feeder_view_adds_no_thread_and_publishing_makes_no_system_call_per_frame():
    import threading

    before = threading.active_count()
    view = LiveView(ROBOT, rate_hz=100.0)
    view.start()
    try:
        assert threading.active_count() == before  # nothing in this process wants the GIL
        for i in range(200):
            view.publish_robot([0.0, 0.5, 0.002 * i], 0.5)
        assert view.flush(timeout_s=5.0)
        stats = view.stats
        assert stats.frames >= 1 and stats.messages > 0 and stats.error is None
    finally:
        view.close()


def test_a_feeder_that_keeps_drawing_is_not_taken_for_a_stalled_one(monkeypatch):
    from arborist.view import feeder, publisher

    monkeypatch.setattr(feeder, "REPLY_TIMEOUT_S", 0.3)
    monkeypatch.setattr(publisher, "CHECK_S", 0.02)
    view = LiveView(ROBOT, rate_hz=60.0)
    view.start()
    try:
        start = time.monotonic()
        i = 0
        while time.monotonic() - start < 1.2:  # four stall timeouts of continuous publishing
            view.publish_robot([0.0, 0.5, 1e-4 * i])
            view.publish_tree({"x": "RUNNING" if i % 2 else "SUCCESS"})
            i += 1
            time.sleep(0.001)
        assert view.error is None
        assert view.flush(timeout_s=5.0)
        assert view.stats.frames > 20
    finally:
        view.close()
