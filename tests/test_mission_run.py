"""Running missions on the mock device: outcomes, the report, Ctrl-C, errors, observers."""

from __future__ import annotations

import json

import pytest
from test_mission_support import ROOT, generic_registry, write

from arborist.drivers import DeviceDisconnected, connect
from arborist.mission import run_mission

NODES = '''
from arborist.behaviours import Node, Param, Status


class Explode(Node):
    """Raise after `after` ticks: KeyboardInterrupt, a device fault, or a plain bug."""

    type_name = "explode"
    after = Param(int, 3, minimum=1)
    kind = Param(str, "interrupt", choices=("interrupt", "device", "bug"))

    def initialise(self) -> None:
        self.ticks = 0

    def update(self) -> Status:
        self.ticks += 1
        if self.ticks < self.after:
            return Status.RUNNING
        if self.kind == "interrupt":
            raise KeyboardInterrupt
        if self.kind == "device":
            from arborist.drivers import DeviceDisconnected
            raise DeviceDisconnected("board unplugged")
        raise ZeroDivisionError("plugin bug")

    def terminate(self, new_status) -> None:
        self.context.report.note("explode terminated", status=new_status.name)


class RecordObject(Node):
    """Report an object through context.report, then succeed."""

    type_name = "record_object"

    def update(self) -> Status:
        report = self.context.report
        report.detected("obj-1", colour="green")
        report.measured("obj-1", mass_g=48.5)
        report.failed("obj-1", "grasp slipped", node=self.name)
        report.decided("obj-1", bin="green")
        report.done("obj-1", placed=True)
        return Status.SUCCESS
'''


class Spy:
    """A mock robot that records stop() and close() calls."""

    def __init__(self, robot):
        self.robot = robot
        self.calls: list[str] = []

    def __getattr__(self, name):
        return getattr(self.robot, name)

    def stop(self):
        self.calls.append("stop")
        return self.robot.stop()

    def close(self):
        self.calls.append("close")
        self.robot.close()


@pytest.fixture
def registry():
    return generic_registry()


@pytest.fixture
def spy_connect():
    spies: list[Spy] = []

    def factory(device, mission, seed, realtime):
        spies.append(Spy(connect(device, robot=mission.robot, seed=seed, realtime=realtime)))
        return spies[-1]

    factory.spies = spies
    return factory


def mission(tmp_path, tree: str, **top) -> object:
    write(tmp_path, "plugins/nodes.py", NODES)
    extra = "".join(f"{k}: {v}\n" for k, v in top.items())
    return write(tmp_path, "m.yaml", f"plugins: plugins\ndevice: mock\n{extra}tree:\n{tree}")


def run(path, registry, connect_with, **options):
    return run_mission(
        path, registry=registry, connect=connect_with, report_path=path.parent / "r.json", **options
    )


def test_example_sort_shaped_mission_succeeds_in_robot_time(tmp_path, registry):
    result = run_mission(
        ROOT / "missions/examples/sort_shaped.yaml",
        seed=3,
        registry=registry,
        report_path=tmp_path / "r.json",
    )
    assert result.outcome == "success" and result.exit_code == 0
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["mission"] == "sort-shaped" and report["device"] == "mock"
    assert report["seed"] == 3
    # 3 objects x (0.1 approach + 0.06 grasp + 0.08 place) of robot time at 50 Hz ticks
    assert 0.7 <= report["duration_s"] <= 0.9
    placed = [line for line in report["log"] if line["message"] == "placed"]
    assert len(placed) == 3
    grasp = next(n for n in report["nodes"] if n["name"] == "Grasp")
    assert grasp["ticks"]["SUCCESS"] == 3


def test_failure_writes_the_report_with_the_failing_node(tmp_path, registry, spy_connect):
    path = mission(
        tmp_path, "  sequence:\n    - record_object\n    - fail: {reason: bin is full}\n"
    )
    result = run(path, registry, spy_connect)
    assert result.outcome == "failure" and result.exit_code == 1
    report = json.loads(result.report_path.read_text())
    assert report["outcome"] == "failure"
    assert report["reason"].startswith("fail 'fail' at ") and "bin is full" in report["reason"]
    (obj,) = report["objects"]
    assert obj["detected"]["colour"] == "green" and obj["measured"]["mass_g"] == 48.5
    assert obj["decided"]["bin"] == "green" and obj["done"]["placed"] is True
    assert obj["failures"][0]["reason"] == "grasp slipped"
    assert spy_connect.spies[0].calls == ["stop", "close"]


def test_timeout_stops_the_arm(tmp_path, registry, spy_connect):
    path = mission(tmp_path, "  wait: {seconds: 100}\n", timeout_s=0.5, rate_hz=10)
    result = run(path, registry, spy_connect)
    assert result.outcome == "timeout" and result.exit_code == 1
    assert 0.5 <= result.report.duration_s < 0.7
    assert spy_connect.spies[0].calls == ["stop", "close"]


def test_ctrl_c_inside_a_node_stops_the_arm_and_reports(tmp_path, registry, spy_connect):
    path = mission(tmp_path, "  explode: {after: 3, kind: interrupt}\n")
    result = run(path, registry, spy_connect)
    assert result.outcome == "interrupted" and result.exit_code == 130
    report = json.loads(result.report_path.read_text())
    assert report["ticks"] == 2 and report["outcome"] == "interrupted"
    assert spy_connect.spies[0].calls == ["stop", "close"]


@pytest.mark.parametrize(
    ("kind", "error"), [("device", "DeviceDisconnected"), ("bug", "ZeroDivisionError")]
)
def test_errors_in_nodes_end_the_run_safely(tmp_path, registry, spy_connect, kind, error):
    path = mission(tmp_path, f"  explode: {{after: 2, kind: {kind}}}\n")
    result = run(path, registry, spy_connect)
    assert result.outcome == "error" and result.exit_code == 3
    report = json.loads(result.report_path.read_text())
    assert report["reason"].startswith(error)
    assert report["device_error"] is (kind == "device")
    assert error in report["traceback"]
    assert spy_connect.spies[0].calls == ["stop", "close"]


def test_running_nodes_are_terminated_when_the_run_ends_early(tmp_path, registry, spy_connect):
    path = mission(tmp_path, "  explode: {after: 100}\n", timeout_s=0.1)
    result = run(path, registry, spy_connect)
    assert result.outcome == "timeout"
    assert {"t_s", "message", "status"} <= set(result.report.log[-1])
    assert result.report.log[-1]["status"] == "INVALID"


def test_invalid_mission_never_connects(tmp_path, registry):
    path = write(tmp_path, "m.yaml", "tree: {wiat: {seconds: 1}}\n")

    def refuse(*args):
        raise AssertionError("must not connect")

    result = run(path, registry, refuse)
    assert result.outcome == "invalid" and result.exit_code == 2
    report = json.loads(result.report_path.read_text())
    assert report["errors"][0].endswith("unknown node type 'wiat' (did you mean 'wait'?)")


def test_connection_failure_is_a_device_error_with_a_report(tmp_path, registry):
    path = write(tmp_path, "m.yaml", "tree: succeed\n")

    def unplugged(*args):
        raise DeviceDisconnected("no board on /dev/hidraw0")

    result = run(path, registry, unplugged)
    assert result.outcome == "error" and result.exit_code == 3
    assert "no board" in json.loads(result.report_path.read_text())["reason"]


def test_observers_see_every_tick_with_statuses_and_robot_time(tmp_path, registry, spy_connect):
    path = mission(tmp_path, "  sequence: [{wait: {seconds: 0.1}}, succeed]\n", rate_hz=20)
    snapshots = []
    closed = []

    class Observer:
        def __call__(self, snapshot):
            snapshots.append((snapshot.tick, snapshot.time_s, snapshot.statuses_by_name()))

        def close(self):
            closed.append(True)

    result = run(path, registry, spy_connect, observers=[Observer()])
    assert result.outcome == "success"
    assert [s[0] for s in snapshots] == list(range(1, len(snapshots) + 1))
    assert snapshots[0][2]["wait"] == "RUNNING" and snapshots[-1][2]["sequence"] == "SUCCESS"
    assert snapshots[-1][1] == pytest.approx(0.1, abs=0.051)
    assert closed == [True]


def test_for_each_skips_failed_items_or_stops(tmp_path, registry, spy_connect):
    tree = (
        "  for_each:\n    items: xs\n    as: x\n    on_failure: {mode}\n"
        "    child: {{check: {{key: x, op: '>', value: 1}}}}\n"
    )
    for mode, outcome in (("skip", "success"), ("stop", "failure")):
        path = mission(tmp_path, tree.format(mode=mode), blackboard="{xs: [2, 1, 3]}")
        assert run(path, registry, spy_connect).outcome == outcome
    empty = mission(tmp_path, tree.format(mode="stop"), blackboard="{xs: []}")
    result = run(empty, registry, spy_connect)
    assert result.outcome == "success" and result.report.ticks == 1


def test_robot_time_timeout_decorator_fails_a_slow_child(tmp_path, registry, spy_connect):
    tree = (
        "  selector:\n"
        "    - timeout: {seconds: 0.2, child: {wait: {seconds: 5}}}\n"
        "    - set: {key: fell_back, value: true}\n"
    )
    path = mission(tmp_path, tree)
    result = run(path, registry, spy_connect)
    assert result.outcome == "success"
    assert 0.2 <= result.report.duration_s <= 0.25
