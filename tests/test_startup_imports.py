"""Start-up stays cheap: the command line loads no heavy library it does not use."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECK = """
import sys
from arborist.cli import main
try:
    main(sys.argv[1:])
except SystemExit:  # --help and --version exit from argparse
    pass
heavy = sorted(m for m in {forbidden!r} if m in sys.modules)
print("HEAVY:", ",".join(heavy))
"""


def _heavy_after(code: str, *args: str) -> tuple[list[str], str]:
    """The HEAVY: line(s) the code prints when run in a fresh interpreter, and all it printed."""
    done = subprocess.run(
        [sys.executable, "-c", code, *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    return [line for line in done.stdout.splitlines() if line.startswith("HEAVY:")], (
        done.stdout + done.stderr
    )


@pytest.mark.parametrize(
    ("args", "forbidden"),
    [
        (["--help"], ("numpy", "py_trees", "cv2", "scipy", "yaml", "meshcat", "matplotlib")),
        (["validate", "missions/sort.yaml"], ("cv2", "scipy", "meshcat", "matplotlib")),
        (["plugins"], ("cv2", "scipy", "meshcat", "matplotlib")),
    ],
)
def test_commands_import_only_what_they_use(args, forbidden):
    heavy, output = _heavy_after(CHECK.format(forbidden=forbidden), *args)
    assert heavy == ["HEAVY: "], output


def _subcommands(parser) -> dict:
    """Every (sub)command's parser by its words: {("calibrate", "arm"): parser, ...}."""
    import argparse

    found = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                found[(name,)] = sub
                found.update({(name, *k): p for k, p in _subcommands(sub).items()})
    return found


def test_a_parser_built_for_one_command_helps_and_parses_as_the_whole_one():
    # `arborist validate` builds only its own module's options; what a user sees must not
    # depend on that: the command list, each command's help, the parsed values, the errors.
    from arborist.cli import build_parser

    whole = build_parser()
    commands = _subcommands(whole)
    assert ("validate",) in commands and ("calibrate", "arm") in commands
    for words, sub in commands.items():
        built = build_parser([*words, "--help"])
        assert built.format_help() == whole.format_help()
        assert _subcommands(built)[words].format_help() == sub.format_help(), words
    line = ["run", "missions/sort.yaml", "--seed", "3", "--no-hold"]
    assert vars(build_parser(line).parse_args(line)) == vars(whole.parse_args(line))
    with pytest.raises(SystemExit):
        build_parser(["valdate", "x"]).parse_args(["valdate", "x"])


def test_a_run_without_a_view_loads_no_view_library(tmp_path):
    # meshcat imports IPython, tornado, zmq and PIL: ~0.4 s of every run when it came in
    forbidden = ("meshcat", "IPython", "tornado", "zmq", "scipy", "matplotlib")
    line = ["run", "missions/sort.yaml", "--no-view", "--no-hold", "--report"]
    heavy, output = _heavy_after(CHECK.format(forbidden=forbidden), *line, str(tmp_path / "r.json"))
    assert heavy == ["HEAVY: "], output
    assert json.loads((tmp_path / "r.json").read_text())["outcome"] == "success"


def test_the_run_side_of_a_live_view_does_not_import_meshcat():
    # The feeder process draws the scene (meshcat); the process that publishes to it does not.
    code = """
import sys
from arborist.robot import RobotDescription
from arborist.view import LiveView
with LiveView(RobotDescription.default()) as view:
    print("URL:", view.start())
    view.publish_robot([0.1, 0.2, 0.3])
print("HEAVY:", ",".join(m for m in ("meshcat", "IPython") if m in sys.modules))
"""
    heavy, output = _heavy_after(code)
    assert "URL: http://127.0.0.1:" in output
    assert heavy == ["HEAVY: "], output
