"""Hostile missions, one class each: a clear error at file:line:col, fast, never a traceback.

Each case is what an attacker (or a slip of the keyboard) wrote into a mission: integers too big
for a float, paths with NUL bytes or unknown users, endless and special files, alias bombs,
subtree fan-outs and chains, control characters, plugins that exit while importing.
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_mission_support import ROOT, write

from arborist.cli import main
from arborist.drivers import connect
from arborist.mission import run_mission, validate_mission
from arborist.mission.load import Trust
from arborist.mission.validate import MAX_SUBTREE_DEPTH, MAX_TREE_NODES
from arborist.yamlsource import MAX_DEPTH, MAX_FILE_BYTES, MAX_VALUES

HUGE = "9" * 400
SORT = (ROOT / "missions/sort.yaml").read_text(encoding="utf-8")


def issues(path) -> list[str]:
    started = time.monotonic()
    _, found = validate_mission(path)
    assert time.monotonic() - started < 10, "validation must stay fast on hostile input"
    for issue in found:
        assert issue.file and issue.line >= 1 and issue.column >= 1
    return [str(i) for i in found]


def cli(*args: str, timeout: float = 60, **kwargs) -> subprocess.CompletedProcess:
    env = {**os.environ, "ARBORIST_NO_VIEW": "1"}
    result = subprocess.run(
        [sys.executable, "-m", "arborist", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        **kwargs,
    )
    assert "Traceback" not in result.stderr + result.stdout
    return result


@pytest.mark.parametrize(
    ("line", "where", "says"),
    [
        (f"rate_hz: {HUGE}", "rate_hz", "expected a finite number"),
        (f"timeout_s: {HUGE}", "timeout_s", "expected a finite number"),
        ("rate_hz: 0.001", "rate_hz", "must be >= 1 and <= 1000 Hz"),
        ("rate_hz: 1.0e-6", "rate_hz", "must be >= 1 and <= 1000 Hz"),
        ("timeout_s: 1.0e+9", "timeout_s", "must be > 0 and <= 86400 s"),
    ],
)
def test_core_numbers_out_of_bounds(tmp_path, line, where, says):
    path = write(tmp_path, "m.yaml", f"device: mock\n{line}\ntree: succeed\n")
    (found,) = issues(path)
    assert found.startswith(f"{path}:2:") and f"{where}: {says}" in found


def test_huge_integers_in_weight_classes_and_node_parameters(tmp_path):
    text = SORT.replace("light: [0, 100]", f"light: [0, {HUGE}]")
    path = write(tmp_path / "missions", "sort.yaml", text)
    for folder in ("worlds", "cameras"):
        (tmp_path / "missions" / folder).symlink_to(ROOT / "missions" / folder)
    found = issues(path)
    assert any(f.startswith(f"{path}:12:") and "weight class 'light'" in f for f in found), found
    path = write(tmp_path, "m.yaml", f"device: mock\ntree: {{wait: {{seconds: {HUGE}}}}}\n")
    (found,) = issues(path)
    assert found.startswith(f"{path}:2:") and "seconds" in found and "must be finite" in found


@pytest.mark.parametrize("key", ["include", "plugins", "world", "camera", "robot"])
@pytest.mark.parametrize(
    ("value", "says"),
    [
        ("~nosuchuser_arborist/x.yaml", "cannot resolve the path"),
        ("a\\0b.yaml", "NUL byte"),
        ("x" * 300 + ".yaml", "longer than 255"),
        ("/".join(["d"] * 2100) + ".yaml", "longer than 4096"),
    ],
)
def test_unusable_paths_are_field_errors(tmp_path, key, value, says):
    path = write(tmp_path, "m.yaml", f'device: mock\n{key}: "{value}"\ntree: succeed\n')
    found = issues(path)
    if key == "robot" and value.startswith("~"):
        says = "cannot read"  # a robot path is not ~-expanded: that is a file name
    assert any(f.startswith(f"{path}:2:") and says in f for f in found), found


def test_a_long_chain_of_subtrees_is_one_error(tmp_path):
    names = [f"s{i}" for i in range(3000)]
    body = "".join(f"  {a}: {{subtree: {b}}}\n" for a, b in itertools.pairwise(names))
    path = write(tmp_path, "m.yaml", f"subtrees:\n{body}  s2999: succeed\ntree: {{subtree: s0}}\n")
    found = issues(path)
    assert any(f"subtrees nest more than {MAX_SUBTREE_DEPTH} deep" in f for f in found), found


def test_a_subtree_fan_out_is_refused_before_it_is_built(tmp_path):
    levels = 22
    body = "".join(
        f"  s{i}: {{sequence: [{{subtree: s{i + 1}}}, {{subtree: s{i + 1}}}]}}\n"
        for i in range(levels)
    )
    path = write(
        tmp_path,
        "m.yaml",
        f"device: mock\nsubtrees:\n{body}  s{levels}: succeed\ntree: {{subtree: s0}}\n",
    )
    started = time.monotonic()
    found = issues(path)
    assert time.monotonic() - started < 2
    assert any(f"more than {MAX_TREE_NODES} nodes" in f for f in found), found
    result = run_mission(path, report_path=tmp_path / "r.json")
    assert result.outcome == "invalid" and result.exit_code == 2


@pytest.mark.parametrize("where", ["blackboard", "tree"])
def test_alias_bombs_are_refused_before_expansion(tmp_path, where):
    levels = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        name, previous = chr(97 + i), chr(96 + i)
        levels.append(f"{name}: &{name} [" + ", ".join([f"*{previous}"] * 10) + "]")
    bomb = "\n".join(f"  {line}" for line in levels)
    if where == "blackboard":
        text = f"device: mock\nblackboard:\n{bomb}\ntree: succeed\n"
    else:
        text = f"device: mock\nblackboard:\n{bomb}\ntree: {{sequence: *i}}\n"
    path = write(tmp_path, "m.yaml", text)
    (found,) = issues(path)
    assert f"more than {MAX_VALUES} values" in found and "alias" in found


def test_deep_nesting_is_refused(tmp_path):
    path = write(tmp_path, "m.yaml", "tree: " + "[" * 5000 + "]" * 5000 + "\n")
    (found,) = issues(path)
    assert f"nests more than {MAX_DEPTH} levels deep" in found


def test_control_characters_are_reported_where_they_are(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("device: mock\ntree:\n  sequence:\n    - log: {message: 'a\x07b'}\n")
    (found,) = issues(path)
    assert found.startswith(f"{path}:4:24:") and "#x0007" in found


def test_special_and_oversized_files_are_refused(tmp_path):
    assert "a character device, not a regular file" in issues("/dev/zero")[0]
    fifo = tmp_path / "m.yaml"
    os.mkfifo(fifo)
    assert "a FIFO, not a regular file" in issues(fifo)[0]  # and it does not block
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * MAX_FILE_BYTES + "\n")
    assert f"more than the {MAX_FILE_BYTES} allowed" in issues(big)[0]
    for key in ("robot", "world", "camera", "include"):
        path = write(tmp_path, f"{key}.yaml", f"device: mock\n{key}: /dev/zero\ntree: succeed\n")
        found = [str(i) for i in validate_mission(path, trust=Trust(folders=(Path("/dev"),)))[1]]
        assert any(f.startswith(f"{path}:2:") and "regular file" in f for f in found), found
        assert not any("no such file" in f for f in found), found


@pytest.mark.parametrize(
    ("code", "says"),
    [
        ("raise SystemExit(0)", "SystemExit(0)"),
        ("import sys\nsys.exit(7)", "SystemExit(7)"),
        ("raise KeyboardInterrupt", "KeyboardInterrupt"),
        ("def f():\n    f()\nf()", "RecursionError"),
    ],
)
def test_plugins_that_exit_while_importing_are_that_plugins_error(tmp_path, capsys, code, says):
    write(tmp_path, "plugins/bad.py", code + "\n")
    path = write(tmp_path, "m.yaml", "device: mock\nplugins: plugins\ntree: succeed\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "bad.py" in err and says in err
    assert main(["run", str(path), "--report", str(tmp_path / "r.json")]) == 2
    assert json.loads((tmp_path / "r.json").read_text())["outcome"] == "invalid"


def test_a_plugin_exiting_0_is_exit_2_from_the_command_too(tmp_path):
    write(tmp_path, "plugins/bad.py", "raise SystemExit(0)\n")
    path = write(tmp_path, "m.yaml", "device: mock\nplugins: plugins\ntree: succeed\n")
    result = cli("validate", str(path))
    assert result.returncode == 2 and "SystemExit(0)" in result.stderr


EXITING_NODE = '''
import sys

from arborist.behaviours import Node, Status


class Leave(Node):
    """Call sys.exit in update()."""

    type_name = "leave"

    def update(self) -> Status:
        sys.exit(5)
'''


def test_a_node_calling_sys_exit_stops_the_arm_and_writes_the_report(tmp_path, capsys):
    write(tmp_path, "plugins/leave.py", EXITING_NODE)
    path = write(tmp_path, "m.yaml", "device: mock\nplugins: plugins\ntree: leave\n")
    assert main(["run", str(path), "--report", str(tmp_path / "r.json")]) == 3
    assert "Traceback" not in capsys.readouterr().err
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["outcome"] == "error" and report["reason"].startswith("SystemExit: 5")
    calls = []

    def spy_connect(device, mission, seed, realtime):
        robot = connect(device, robot=mission.robot, seed=seed)
        stop = robot.stop
        robot.stop = lambda: (calls.append("stop"), stop())[1]
        return robot

    result = run_mission(path, report_path=tmp_path / "r2.json", connect=spy_connect)
    assert result.exit_code == 3 and calls == ["stop"]  # the arm was held


@pytest.mark.parametrize(
    "line",
    [
        '{"type":"tick","tick":1,"t":1' + "0" * 400 + ',"status":"S"}',
        "[" * 100_000 + "]" * 100_000,
    ],
)
def test_replay_of_a_hostile_tree_log_ends_cleanly(tmp_path, line):
    log = tmp_path / "x.tree.jsonl"
    header = '{"type":"tree","version":1,"rows":[{"id":"a","name":"a","depth":0,"kind":"leaf"}]}'
    log.write_text(header + "\n" + line + "\n")
    result = cli("replay", "--tree", str(log), "--no-wait", timeout=60)
    assert result.returncode in (2, 3) and result.stderr.startswith("arborist")


def test_bad_cli_values_are_usage_errors(tmp_path):
    assert cli("run", "missions/sort.yaml", "--seed", "-1", cwd=ROOT).returncode == 2
    assert cli("run", "missions/sort.yaml", "--seed", HUGE, cwd=ROOT).returncode == 2
    assert cli("validate", "/dev/null/x").returncode == 2


def sort_variant(tmp_path, old: str, new: str) -> Path:
    """missions/sort.yaml with one change, beside the shipped worlds and cameras."""
    assert old in SORT
    path = write(tmp_path / "missions", "sort.yaml", SORT.replace(old, new))
    for folder in ("worlds", "cameras"):
        link = tmp_path / "missions" / folder
        if not link.exists():
            link.symlink_to(ROOT / "missions" / folder)
    return path


@pytest.mark.parametrize(
    ("source", "says"),
    [
        ("-1", "a camera index is 0..63, got -1"),
        ("'-3'", "a camera index is 0..63, got -3"),
        ("64", "a camera index is 0..63, got 64"),
        (HUGE, "a camera index is 0..63"),
        ("/dev/nosuchcamera", "/dev/nosuchcamera: cannot open it"),
        ("/dev/null", "is a camera device"),  # checked: a character device, so accepted
        ("nosuch.avi", "missions/nosuch.avi: cannot open it"),
    ],
)
def test_camera_sources_are_checked_before_opencv_sees_them(tmp_path, source, says):
    path = sort_variant(tmp_path, "source: sim,", f"source: {source},")
    found = issues(path)
    if source == "/dev/null":
        assert not any("source" in f for f in found), found
        return
    assert any(f.startswith(f"{path}:8:") and "camera: source: " in f and says in f for f in found)


def test_a_sim_camera_needs_a_world(tmp_path):
    path = sort_variant(tmp_path, "world: worlds/default.yaml\n", "")
    found = issues(path)
    assert any("camera: the simulated camera (source: sim) films the mission's world" in f
               for f in found), found  # fmt: skip


def test_a_blackboard_value_of_the_wrong_type_for_a_port(tmp_path):
    path = write(
        tmp_path,
        "m.yaml",
        "device: mock\nblackboard:\n  target: 5\ntree:\n  sequence: [sortable]\n",
    )
    _, found = validate_mission(path)
    (problem,) = [str(f) for f in found if "blackboard" in str(f)]
    assert problem.startswith(f"{path}:3:11: blackboard: 'target' is read by sortable")
    assert "expected a mapping, got int 5" in problem


def test_what_validates_runs_detect_with_a_colour_named_twice(tmp_path):
    mission = ROOT / "missions/skills/detect.yaml"
    text = mission.read_text().replace(
        "detect: {min_objects: 6}", "detect: {colours: [green, green]}"
    )
    path = write(tmp_path / "missions/skills", "detect.yaml", text)
    for folder in ("worlds", "cameras"):
        (tmp_path / "missions" / folder).symlink_to(ROOT / "missions" / folder)
    assert issues(path) == []
    result = run_mission(path, report_path=tmp_path / "r.json")
    assert result.outcome == "success", result.reason
