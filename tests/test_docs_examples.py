"""Every code block of the guides that shows a node, a mission or a test runs, so no guide can
drift from the code.

The python and yaml blocks of docs/*.md and README.md are found and run, one doc at a time in a
folder of its own (with `missions` linked to the repository's, so `missions/sort.yaml` means what
it says in the guide), in the order they appear:

- right above a block, `<!-- fragment -->` (or `<!-- fragment: why -->`) marks an excerpt that
  cannot run on its own (skipped); `<!-- in: FOLDER -->` runs a mission block as if it sat in
  that folder of the repository (its relative paths resolve there; nothing is written there);
  `<!-- from: PATH -->` an excerpt of a file that its own tests run (tests/test_testing_kit.py
  checks it is verbatim there: skipped here); `<!-- file: NAME -->` writes the block to NAME in
  the doc's folder for the blocks after it (a plugin folder, a mission);
- a python block with a `def test_` is written to a test file and run with pytest; any other
  python block is run as a script;
- a yaml block with a `tree:` is a mission: `arborist validate` passes, and it runs to success
  on its device (sim unless it says mock; hid missions are only validated);
- an unmarked yaml block that is not a mission fails the test, as does any block that does not
  run, naming the guide's file and line.

Blocks in other languages (sh, console, toml, text) are not run.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
GUIDES = [*sorted((ROOT / "docs").glob("*.md")), ROOT / "README.md"]
RUN_TIMEOUT_S = 300
_FENCE = re.compile(r"^```(\w*)\s*$")
_MARK = re.compile(r"^<!--\s*(fragment\b.*?|(?:from|file|in):\s*\S+)\s*-->\s*$")


@dataclass(frozen=True)
class Block:
    """One fenced code block: its guide, 1-based line of the opening fence, language, text and
    the marker right above it ('' if none)."""

    guide: Path
    line: int
    language: str
    text: str
    mark: str

    @property
    def where(self) -> str:
        return f"{self.guide.relative_to(ROOT)}:{self.line}"


def blocks_of(guide: Path) -> list[Block]:
    """The fenced blocks of a Markdown file, in order."""
    lines = guide.read_text(encoding="utf-8").splitlines()
    found = []
    i = 0
    while i < len(lines):
        opening = _FENCE.match(lines[i])
        if opening is None:
            i += 1
            continue
        end = i + 1
        while end < len(lines) and not lines[end].startswith("```"):
            end += 1
        mark = _MARK.match(lines[i - 1]) if i > 0 else None
        text = "\n".join(lines[i + 1 : end]) + "\n"
        found.append(Block(guide, i + 1, opening.group(1), text, mark.group(1) if mark else ""))
        i = end + 1
    return found


def _env(folder: Path) -> dict[str, str]:
    env = {**os.environ, "ARBORIST_NO_VIEW": "1"}
    env["ARBORIST_TRUST"] = str(ROOT / "missions")  # linked into the folder: the repo's own
    env["PYTHONPATH"] = os.pathsep.join([str(folder), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _run(args: list[str], folder: Path, block: Block) -> subprocess.CompletedProcess:
    try:
        return subprocess.run(
            args, cwd=folder, env=_env(folder), capture_output=True, text=True,
            timeout=RUN_TIMEOUT_S,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        pytest.fail(f"{block.where}: did not finish within {RUN_TIMEOUT_S} s")


def _check(result: subprocess.CompletedProcess, block: Block, what: str) -> None:
    if result.returncode != 0:
        pytest.fail(
            f"{block.where}: the {block.language} block {what} failed (exit {result.returncode}); "
            f"mark it <!-- fragment --> if it is an excerpt\n{result.stdout[-3000:]}"
            f"\n{result.stderr[-3000:]}"
        )


def run_block(block: Block, folder: Path) -> str:
    """Run one block in the guide's folder; what it did ('skipped ...' for marked ones)."""
    if block.mark.startswith(("fragment", "from:")):
        return f"skipped ({block.mark})"
    if block.mark.startswith("file:"):
        target = folder / block.mark.split(":", 1)[1].strip()
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(block.text, encoding="utf-8")
        return f"wrote {target.name}"
    name = f"{block.guide.stem.replace('-', '_')}_{block.line}"
    if block.mark.startswith("in:"):
        folder = _beside(folder, block.mark.split(":", 1)[1].strip())
    if block.language == "python":
        if re.search(r"^\s*def test_", block.text, re.MULTILINE):
            path = folder / f"test_{name}.py"
            path.write_text(block.text, encoding="utf-8")
            args = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", path.name]
            _check(_run(args, folder, block), block, "as a pytest file")
            return "tested"
        path = folder / f"{name}.py"
        path.write_text(block.text, encoding="utf-8")
        _check(_run([sys.executable, path.name], folder, block), block, "as a script")
        return "ran"
    data = yaml.safe_load(block.text)
    if not isinstance(data, dict) or "tree" not in data:
        pytest.fail(
            f"{block.where}: a yaml block that is not a whole mission (no tree:); mark it "
            "<!-- fragment --> or make it one"
        )
    path = folder / f"{name}.yaml"
    path.write_text(block.text, encoding="utf-8")
    arborist = [sys.executable, "-m", "arborist"]
    _check(_run([*arborist, "validate", path.name], folder, block), block, "validate")
    if data.get("device", "sim") == "hid":
        return "validated"
    run = [*arborist, "run", path.name, "--no-view", "--no-hold", "--report", f"{name}.json"]
    _check(_run(run, folder, block), block, "run")
    return "ran the mission"


def _beside(tmp_path: Path, relative: str) -> Path:
    """A folder that looks like ROOT/relative (its files and its parent's, linked) where new
    files land in tmp_path only."""
    source = ROOT / relative
    folder = tmp_path / "in" / relative
    folder.mkdir(parents=True, exist_ok=True)
    for entry in source.iterdir():
        if not (folder / entry.name).exists():
            (folder / entry.name).symlink_to(entry)
    for entry in source.parent.iterdir():
        if entry != source and not (folder.parent / entry.name).exists():
            (folder.parent / entry.name).symlink_to(entry)
    return folder


def _prepared(tmp_path: Path) -> Path:
    (tmp_path / "missions").symlink_to(ROOT / "missions")
    return tmp_path


@pytest.mark.parametrize("guide", GUIDES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_block_of_the_guide_runs(guide, tmp_path):
    folder = _prepared(tmp_path)
    done = [(block.where, run_block(block, folder)) for block in blocks_of(guide)
            if block.language in ("python", "yaml")]  # fmt: skip
    assert all(what for _, what in done)


def test_the_plugin_guides_node_moves_the_arm_and_finishes_on_the_simulator(tmp_path):
    """The plugin guide's own test block checks this; here: that the guide still has it."""
    guide = ROOT / "docs/writing-a-plugin.md"
    blocks = blocks_of(guide)
    node = next(b for b in blocks if b.mark.startswith("file:") and "class " in b.text)
    tests = [b for b in blocks if b.language == "python" and "def test_" in b.text]
    assert "move_joints" in node.text
    assert any('connect_homed("sim"' in b.text and "moved" in b.text for b in tests)
    assert any("device: sim" in b.text for b in blocks if b.language == "yaml")


def test_an_unmarked_block_that_does_not_run_fails_naming_its_line(tmp_path):
    guide = tmp_path / "guide.md"
    guide.write_text("# g\n\nText.\n\n```python\nraise SystemExit(3)\n```\n", encoding="utf-8")
    (block,) = blocks_of(guide)
    assert block.line == 5
    object.__setattr__(block, "guide", ROOT / "docs" / "guide.md")  # name it as a guide would
    with pytest.raises(pytest.fail.Exception, match=r"docs/guide.md:5: the python block"):
        run_block(block, tmp_path)
    marked = Block(block.guide, 5, "python", block.text, "fragment")
    assert run_block(marked, tmp_path).startswith("skipped")
