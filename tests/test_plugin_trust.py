"""Plugin folders run code when a mission is merely validated: they are opt-out and fenced in."""

from __future__ import annotations

from test_mission_support import write

from arborist.cli import main

MARKER_PLUGIN = """
from pathlib import Path

Path(__file__).with_name("imported.marker").write_text("the plugin's code ran")
"""


def plugin_mission(tmp_path):
    """tmp/plugins/marker.py and tmp/mission/m.yaml naming ../plugins."""
    write(tmp_path, "plugins/marker.py", MARKER_PLUGIN)
    return write(tmp_path, "mission/m.yaml", "device: mock\nplugins: ../plugins\ntree: succeed\n")


def test_validating_runs_a_plugin_folders_code(tmp_path):
    write(tmp_path, "plugins/marker.py", MARKER_PLUGIN)
    mission = write(tmp_path, "m.yaml", "device: mock\nplugins: plugins\ntree: succeed\n")
    assert main(["validate", str(mission)]) == 0
    assert (tmp_path / "plugins/imported.marker").exists()


def test_no_plugin_folders_loads_none(tmp_path, capsys):
    write(tmp_path, "plugins/marker.py", MARKER_PLUGIN)
    mission = write(tmp_path, "m.yaml", "device: mock\nplugins: plugins\ntree: succeed\n")
    assert main(["validate", "--no-plugin-folders", str(mission)]) == 2
    assert "plugin folders are off (--no-plugin-folders)" in capsys.readouterr().err
    report = tmp_path / "r.json"
    assert main(["run", "--no-plugin-folders", str(mission), "--report", str(report)]) == 2
    assert not (tmp_path / "plugins/imported.marker").exists()


def test_plugin_folders_outside_the_mission_need_trust(tmp_path, capsys, monkeypatch):
    mission = plugin_mission(tmp_path)
    assert main(["validate", str(mission)]) == 2
    err = capsys.readouterr().err
    assert "m.yaml:2:10: plugins:" in err and "is outside the mission's folder" in err
    assert "--trust" in err
    assert not (tmp_path / "plugins/imported.marker").exists()
    assert main(["validate", "--trust", str(tmp_path / "plugins"), str(mission)]) == 0
    assert (tmp_path / "plugins/imported.marker").exists()
    (tmp_path / "plugins/imported.marker").unlink()
    monkeypatch.setenv("ARBORIST_TRUST", str(tmp_path))
    assert main(["validate", str(mission)]) == 0


def test_includes_outside_the_mission_need_trust(tmp_path, capsys):
    write(tmp_path, "lib/shared.yaml", "subtrees:\n  pick: succeed\n")
    mission = write(
        tmp_path,
        "mission/m.yaml",
        "device: mock\ninclude: ../lib/shared.yaml\ntree: {subtree: pick}\n",
    )
    assert main(["validate", str(mission)]) == 2
    assert "include:" in capsys.readouterr().err
    assert main(["validate", "--trust", str(tmp_path / "lib"), str(mission)]) == 0
    absolute = write(tmp_path, "mission/abs.yaml", "include: /etc/passwd\ntree: succeed\n")
    assert main(["validate", str(absolute)]) == 2
    assert "/etc/passwd is outside the mission's folder" in capsys.readouterr().err
