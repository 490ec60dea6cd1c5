"""`arborist tree --format png` renders the mission tree through py_trees' display and Graphviz."""

from pathlib import Path

from arborist.cli import main

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_sort_mission_tree_renders_as_png(tmp_path, capsys):
    output = tmp_path / "sort.png"
    assert (
        main(
            [
                "tree",
                str(ROOT / "missions" / "sort.yaml"),
                "--format",
                "png",
                "--output",
                str(output),
            ]
        )
        == 0
    )
    assert output.read_bytes()[:8] == PNG_MAGIC
    assert output.stat().st_size > 5_000  # a drawn tree, not an empty canvas
    assert f"wrote {output}" in capsys.readouterr().out


def test_dot_output_names_every_node(capsys):
    assert main(["tree", str(ROOT / "missions" / "sort.yaml"), "--format", "dot"]) == 0
    dot = capsys.readouterr().out
    for name in ("Sort the table", "detect", "approach", "grasp", "weigh", "place"):
        assert name in dot
