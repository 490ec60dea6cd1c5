"""The node examples of docs/writing-a-plugin.md are real: each loads as a plugin and behaves
as the guide says (written to a plugin folder and imported the way a mission would)."""

from __future__ import annotations

import re
from pathlib import Path

import py_trees
import pytest

from arborist.mission.registry import builtin_registry

ROOT = Path(__file__).resolve().parents[1]
GUIDE = (ROOT / "docs" / "writing-a-plugin.md").read_text()
NODE_BLOCKS = [b for b in re.findall(r"```python\n(.*?)```", GUIDE, re.DOTALL) if "type_name" in b]


def load_block(tmp_path: Path, block: str):
    """The registry after loading the block as a plugin folder's only module."""
    folder = tmp_path / "guide"
    folder.mkdir()
    (folder / "example.py").write_text(block)
    registry = builtin_registry()
    assert registry.load_folder(folder) == []
    return registry


@pytest.mark.parametrize("block", NODE_BLOCKS, ids=lambda b: re.search(r"class (\w+)", b)[1])
def test_every_node_in_the_guide_registers(tmp_path, block):
    type_name = re.search(r'type_name = "(\w+)"', block)[1]
    assert load_block(tmp_path, block).get(type_name) is not None


def test_the_guides_failing_node_fails_with_its_code(tmp_path):
    (block,) = [b for b in NODE_BLOCKS if "class Inspect" in b]
    inspect = load_block(tmp_path, block).get("inspect").node_class
    py_trees.blackboard.Blackboard.clear()
    client = py_trees.blackboard.Client(name="test")
    client.register_key(key="part", access=py_trees.common.Access.WRITE)
    client.set("part", {"scratched": True})
    node = inspect()
    node.tick_once()
    assert node.status == py_trees.common.Status.FAILURE
    assert (node.failure_code, node.feedback_message) == ("scratched", "the part is scratched")
    assert inspect.possible_failures() == {"failed", "scratched"}
