"""What `arborist run` does with its view at the end (--hold), and the tree as a picture.

The hold is decided by `hold_seconds`: --hold SECONDS or --no-hold when given, else until Ctrl-C on
a terminal and not at all when stdin is not one (scripts, CI). `ViewHold` keeps the views a run
closed open until its wait ends.
"""

from __future__ import annotations

import math
import shutil
import time

import pytest

from arborist.cli import main
from arborist.cli.mission import hold_seconds
from arborist.view import LiveView
from arborist.view.backend import RecordingSink
from arborist.view.session import ViewHold, run_observers

FALLBACK = "missions/examples/fallback.yaml"


def test_the_hold_is_for_ever_on_a_terminal_and_not_at_all_in_a_pipe():
    assert hold_seconds(None, interactive=True) == math.inf
    assert hold_seconds(None, interactive=False) == 0.0
    assert hold_seconds(2.5, interactive=False) == 2.5
    assert hold_seconds(0.0, interactive=True) == 0.0  # --no-hold


def test_a_held_view_outlives_its_close_until_the_wait_ends(capsys):
    sink = RecordingSink()
    with ViewHold() as hold:
        view = LiveView(sink_factory=lambda: sink)
        view.hold_by(ViewHold.active)
        view.start()
        view.publish_robot([0.1, 0.2, 0.3], 1.0)
        view.close()  # what the run does at its end
        assert not sink.closed and hold.views == [view]
    started = time.monotonic()
    hold.wait(0.3)
    assert 0.25 < time.monotonic() - started < 5
    assert sink.closed and hold.views == []
    assert "until 0.3 s or Ctrl-C" in capsys.readouterr().out


def test_without_a_view_nothing_holds(capsys):
    with ViewHold() as hold:
        assert run_observers(None, "r.json", view=False) == []
    started = time.monotonic()
    hold.wait(math.inf)  # would wait for ever if a view were kept
    assert time.monotonic() - started < 1
    assert capsys.readouterr().out == ""


def test_run_with_hold_and_no_view_ends_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv("ARBORIST_NO_VIEW", "1")
    report = tmp_path / "r.json"
    started = time.monotonic()
    assert main(["run", FALLBACK, "--hold", "--report", str(report)]) == 0
    assert time.monotonic() - started < 60 and report.is_file()


@pytest.mark.parametrize("value", ["-1", "soon"])
def test_a_bad_hold_is_a_usage_error(value, capsys):
    assert main(["run", FALLBACK, "--hold", value]) == 2
    assert "--hold" in capsys.readouterr().err


def test_validate_counts_the_nodes_a_run_reports(capsys):
    assert main(["validate", "missions/sort.yaml"]) == 0
    assert "valid (15 nodes, 2 subtrees)" in capsys.readouterr().out


def test_tree_dot_is_named_after_the_mission_with_plain_labels(capsys):
    assert main(["tree", "missions/sort.yaml", "--format", "dot"]) == 0
    dot = capsys.readouterr().out
    assert dot.startswith("digraph sort {")
    assert "\u24c2" not in dot and 'label="home*"' not in dot and "pastafarianism" not in dot


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz is not installed")
def test_tree_png_is_written_beside_the_mission(tmp_path, monkeypatch, capsys):
    mission = tmp_path / "m.yaml"
    mission.write_text("device: mock\ntree: {sequence: [{wait: {seconds: 1}}, home, home]}\n")
    monkeypatch.chdir(tmp_path.parent)
    assert main(["tree", str(mission), "--format", "png"]) == 0
    assert (tmp_path / "m.png").stat().st_size > 0
    assert f"wrote {tmp_path / 'm.png'}" in capsys.readouterr().out


def test_help_shows_defaults_once_and_calibrate_says_what_it_calibrates(capsys):
    assert main(["calibrate", "camera", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: calibration.yaml)" in text and "render seed (default: 0)" in text
    assert "(default 9x6)" in text and "(default 9x6) (default" not in text
    assert main(["--help"]) == 0
    assert "calibrate the arm's encoders, its load cells or the camera" in " ".join(
        capsys.readouterr().out.split()
    )
