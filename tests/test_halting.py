"""Halt means stop: a node halted while it moves the arm leaves it at rest where it was.

On the simulator (the real firmware in the loop), `timeout`, `parallel`, a reactive sequence and
`eternal_guard` each halt a moving skill; the arm must come to rest within 1 degree of its
measured pose at the halt and stay there for 2 s of robot time. The same holds for a user plugin
that streams its own setpoints with velocity feed-forward and only declares `resources`.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import py_trees
import pytest
from py_trees.common import Access, Status

from arborist.mission import MissionRun, validate_mission

TOLERANCE_RAD = np.radians(1.0)
WATCH_S = 2.0
MOVER = "{home: {name: mover, pose_deg: [70.0, 20.0, 60.0]}}"

ROOT = Path(__file__).resolve().parents[1]


def guide_block(first_class_line: str) -> str:
    """The python block of docs/writing-a-plugin.md that defines that class (run as written)."""
    guide = (ROOT / "docs" / "writing-a-plugin.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", guide, re.DOTALL)
    (block,) = [b for b in blocks if first_class_line in b]
    return block


SWEEP_PLUGIN = guide_block("class Sweep(Node):")

TREES = {
    "timeout": f"""
        sequence:
          - selector:
              memory: true
              children:
                - timeout: {{seconds: 0.4, child: {MOVER}}}
                - succeed
          - wait: {{seconds: 3.0}}
    """,
    "parallel": f"""
        sequence:
          - parallel:
              policy: success_on_one
              children: [{{wait: {{seconds: 0.4}}}}, {MOVER}]
          - wait: {{seconds: 3.0}}
    """,
    "reactive_sequence": f"""
        selector:
          memory: false
          children:
            - sequence: {{memory: false, children: [{{check: {{key: go}}}}, {MOVER}]}}
            - wait: {{seconds: 5.0}}
    """,
    "eternal_guard": f"""
        selector:
          memory: false
          children:
            - eternal_guard: {{key: go, child: {MOVER}}}
            - wait: {{seconds: 5.0}}
    """,
    "user_plugin": """
        sequence:
          - selector:
              memory: true
              children:
                - timeout: {seconds: 0.4, child: {sweep: {name: mover}}}
                - succeed
          - wait: {seconds: 3.0}
    """,
}


def write_mission(tmp_path: Path, tree: str) -> Path:
    (tmp_path / "plugins").mkdir(exist_ok=True)
    (tmp_path / "plugins" / "sweep.py").write_text(SWEEP_PLUGIN)
    body = textwrap.indent(textwrap.dedent(tree).strip(), "  ")
    path = tmp_path / "halt.yaml"
    path.write_text(
        "name: halt\ndevice: sim\nrate_hz: 100\ntimeout_s: 20\nplugins: [plugins]\n"
        f"blackboard: {{go: true}}\ntree:\n{body}\n"
    )
    return path


def stop_going() -> None:
    client = py_trees.blackboard.Client(name="test")
    client.register_key(key="go", access=Access.WRITE)
    client.set("go", False)


def watch_a_halt(path: Path, *, flip_after_s: float | None = None):
    """Run until `mover` is halted, then 2 s more: (q at the halt, q every tick after, run)."""
    mission, issues = validate_mission(path)
    assert issues == [], [str(i) for i in issues]
    with MissionRun(mission, device="sim", seed=0) as run:
        run.start()
        mover = next(n for n in run.runner.root.iterate() if n.name == "mover")
        was_running, halted_at, after = False, None, []
        while True:
            run.tick()
            now = run.robot.now() - run.start_s
            if halted_at is None:
                if mover.status == Status.RUNNING:
                    was_running = True
                elif was_running and mover.status == Status.INVALID:
                    halted_at = np.asarray(run.robot.status().q, dtype=float)
                    halt_s = now
                if flip_after_s is not None and now >= flip_after_s and was_running:
                    stop_going()
                    flip_after_s = None
                assert now < 5.0, "the mover was never halted"
            else:
                after.append(np.asarray(run.robot.status().q, dtype=float))
                if now - halt_s >= WATCH_S:
                    break
            run.robot.sleep(run.period_s)
        assert run.runner.root.status == Status.RUNNING, "the tree went on after the halt"
        return halted_at, np.array(after), run


@pytest.mark.parametrize("case", sorted(TREES))
def test_a_halted_skill_leaves_the_arm_at_rest_where_it_was(tmp_path, case):
    flip = 0.4 if case in ("reactive_sequence", "eternal_guard") else None
    halted_at, after, run = watch_a_halt(write_mission(tmp_path, TREES[case]), flip_after_s=flip)
    drift = np.abs(after - halted_at).max(axis=1)
    assert drift.max() < TOLERANCE_RAD, f"{case}: {np.degrees(drift.max()):.2f} deg off"
    assert len(after) >= 199  # 2 s at 100 Hz: it stayed there
    stops = [c for c in run.robot.commands if c.name == "stop"]
    assert stops, "no stop was sent at the halt"


def test_the_moving_arm_really_moved_before_the_halt(tmp_path):
    """The control case: without the halt the same skill carries the arm far past that pose."""
    halted_at, _, _ = watch_a_halt(write_mission(tmp_path, TREES["timeout"]))
    home_deg = np.array([0.0, 45.0, 0.0])
    assert np.abs(np.degrees(halted_at) - home_deg).max() > 5.0  # it was moving, away from home
    assert np.degrees(np.abs(halted_at - np.radians([70.0, 20.0, 60.0]))).max() > 5.0


def test_a_grasp_halted_while_closing_opens_the_gripper_again(tmp_path):
    """The gripper goes back to its last state before the halted node: open, nothing held."""
    from arborist.drivers import connect

    path = tmp_path / "grasp.yaml"
    path.write_text(
        "name: grasp\ndevice: sim\nrate_hz: 100\n"
        "blackboard: {target: {id: a, position_m: [0.2, 0.0, 0.015]}}\n"
        "tree:\n  sequence:\n"
        # 0.1 s reading the load cells empty, then closing (0.3 s of travel): halted at 0.2 s
        "    - selector: [{timeout: {seconds: 0.2, child: {grasp: {name: mover}}}}, succeed]\n"
        "    - wait: {seconds: 1.0}\n"
    )
    mission, issues = validate_mission(path)
    assert issues == []
    with connect("sim", seed=0) as robot:
        robot.open_gripper()
        robot.sleep(1.0)
        with MissionRun(mission, robot=robot) as run:
            run.start()
            outcome, _ = run.loop()
            run.finish(outcome, "")
        names = [c.name for c in robot.commands if c.name.endswith("_gripper")]
        assert outcome == "success"
        assert names == ["open_gripper", "close_gripper", "open_gripper"]
        assert robot.status().gripper_opening > 0.9
