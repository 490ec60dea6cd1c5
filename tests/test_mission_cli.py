"""The mission commands: validate, run, tree, plugins, schema, with their exit statuses."""

from __future__ import annotations

import json
import re

import pytest
from test_mission_support import ROOT, patch_entry_points, write

from arborist.cli import main

SORT = str(ROOT / "missions/examples/sort_shaped.yaml")
FALLBACK = str(ROOT / "missions/examples/fallback.yaml")


@pytest.fixture(autouse=True)
def declared_plugins(monkeypatch):
    patch_entry_points(monkeypatch)


def test_validate_valid_mission_exits_0(capsys):
    assert main(["validate", SORT]) == 0
    assert "valid (" in capsys.readouterr().out


def test_validate_lists_every_error_and_exits_2(tmp_path, capsys):
    path = write(tmp_path, "m.yaml", "tree:\n  sequence:\n    - wiat: {seconds: 1}\n    - grsp\n")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:3:7: unknown node type 'wiat' (did you mean 'wait'?)" in err
    assert f"{path}:4:7: unknown node type 'grsp'" in err
    assert "2 error(s)" in err and "Traceback" not in err


def test_validate_missing_or_binary_file_is_an_error_not_a_traceback(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"\xff\xfe\x00tree")
    assert main(["validate", str(binary)]) == 2
    err = capsys.readouterr().err
    assert "cannot read" in err and "not UTF-8" in err and "Traceback" not in err


def test_run_success_prints_lines_and_writes_the_report(tmp_path, capsys):
    report = tmp_path / "out.json"
    code = main(
        ["run", SORT, "--device", "mock", "--seed", "7", "--report", str(report), "--no-view"]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "SUCCESS  wait 'Place'" in out and f"report: {report}" in out
    assert json.loads(report.read_text())["seed"] == 7


def test_run_failure_and_invalid_exit_codes(tmp_path, capsys):
    failing = write(tmp_path, "f.yaml", "device: mock\ntree: {fail: {reason: no objects}}\n")
    assert main(["run", str(failing), "--report", str(tmp_path / "f.json")]) == 1
    assert "no objects" in capsys.readouterr().err
    invalid = write(tmp_path, "i.yaml", "tree: {wait: {seconds: -2}}\n")
    assert main(["run", str(invalid), "--report", str(tmp_path / "i.json")]) == 2
    assert json.loads((tmp_path / "i.json").read_text())["outcome"] == "invalid"


def test_run_default_report_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", FALLBACK, "--seed", "4"]) == 0
    assert json.loads((tmp_path / "runs/fallback-mock-4.json").read_text())["outcome"] == "success"


def test_tree_text_and_dot(tmp_path, capsys):
    assert main(["tree", SORT]) == 0
    text = capsys.readouterr().out
    assert "Sort everything" in text and "Pick and place" in text and "Grasp" in text
    assert main(["tree", SORT, "--format", "dot", "--output", str(tmp_path / "t.dot")]) == 0
    assert "digraph" in (tmp_path / "t.dot").read_text()
    nested = tmp_path / "new" / "folders" / "t.dot"  # the folders are made
    assert main(["tree", SORT, "--format", "dot", "--output", str(nested)]) == 0
    assert "digraph" in nested.read_text()


@pytest.mark.parametrize("fmt", ["dot", "png"])
def test_tree_refuses_an_output_it_cannot_write(tmp_path, capsys, fmt):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    for output, message in ((tmp_path, "is a folder, not a file"),
                            (blocker / "t.out", f"cannot write in {blocker}")):  # fmt: skip
        assert main(["tree", SORT, "--format", fmt, "--output", str(output)]) == 2
        assert f"arborist tree: --output {output}: {message}" in capsys.readouterr().err


def test_plugins_lists_types_parameters_and_ports(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "wait  [leaf]" in out and "seconds: float [s] >= 0.0 (required)" in out
    assert "items <- <required>: list" in out and "retry  [decorator]" in out
    grasp = re.split(r"\n {0,2}\S", out.split("  grasp  [leaf]", 1)[1], maxsplit=1)[0]
    assert "commands: arm, gripper" in grasp and "fails with: config, grasp_missed" in grasp


def test_schema_accepts_the_examples_and_rejects_typos(capsys):
    import jsonschema as jsonschema
    import yaml

    assert main(["schema", "--mission", FALLBACK]) == 0
    schema = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    for path in (SORT, FALLBACK):
        data = yaml.safe_load(open(path))
        assert list(validator.iter_errors(data)) == [], path
    assert list(validator.iter_errors({"tree": {"wiat": {"seconds": 1}}}))
    assert list(validator.iter_errors({"tree": {"wait": {"seconds": "x"}}}))
    assert "count" in json.dumps(schema), "folder plugins of --mission appear in the schema"


def test_live_terminal_view_draws_the_tree_with_statuses(tmp_path):
    import io

    from test_mission_support import generic_registry

    from arborist.mission import run_mission
    from arborist.mission.terminal import TerminalView

    stream = io.StringIO()
    view = TerminalView(stream=stream, live=True, refresh_s=0.0)
    result = run_mission(
        SORT, registry=generic_registry(), observers=[view], report_path=tmp_path / "r.json"
    )
    assert result.outcome == "success"
    text = stream.getvalue()
    assert "✔ Sort everything" in text and "Pick and place" in text and "tick 41" in text


def test_a_view_host_this_machine_cannot_listen_on_is_refused_before_the_run(tmp_path, capsys):
    report = tmp_path / "r.json"
    argv = ["run", SORT, "--device", "mock", "--report", str(report), "--view-host"]
    assert main([*argv, "203.0.113.7"]) == 2  # another machine's address (TEST-NET-3)
    assert "this machine cannot listen on 203.0.113.7" in capsys.readouterr().err
    assert not report.exists()  # refused before anything ran
    from arborist.cli import build_parser

    parsed = build_parser(argv).parse_args([*argv, "127.0.0.1"])
    assert parsed.view_host == "127.0.0.1"


def test_a_view_host_setting_this_machine_cannot_listen_on_is_refused_too(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setenv("ARBORIST_VIEW_HOST", "203.0.113.7")
    monkeypatch.delenv("ARBORIST_NO_VIEW", raising=False)
    report = tmp_path / "r.json"
    assert main(["run", SORT, "--device", "mock", "--report", str(report)]) == 2
    err = capsys.readouterr().err
    assert "the setting ARBORIST_VIEW_HOST: this machine cannot listen on 203.0.113.7" in err
    assert not report.exists()
