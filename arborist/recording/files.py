"""The files of one recorded run, named after its report: runs/sort-sim-0.json -> runs/sort-sim-0.*.

    runs/sort-sim-0.json    the run report (JSON)
    runs/sort-sim-0.mcap    the recording: every channel of arborist.recording.channels

Runs recorded before the MCAP format left `<run>.telemetry.csv` and `<run>.tree.jsonl`
instead; `arborist replay` still plays those (`RunFiles.telemetry` / `.tree` name them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

SUFFIXES = (".mcap", ".tree.jsonl", ".telemetry.csv", ".json")


@dataclass(frozen=True)
class RunFiles:
    """The files of one recorded run: its report, its MCAP recording, and the older format's."""

    report: Path
    recording: Path
    telemetry: Path
    tree: Path

    @property
    def legacy(self) -> tuple[Path, Path]:
        """The files of the older format (telemetry CSV, tree JSON lines)."""
        return self.telemetry, self.tree

    def all(self) -> tuple[Path, ...]:
        """Every file a run may leave (report, recording, older-format files)."""
        return (self.report, self.recording, self.telemetry, self.tree)


def run_files(run: str | Path) -> RunFiles:
    """File names of a run from its report path, recording path or stem."""
    path = Path(run)
    name = path.name
    for suffix in SUFFIXES:
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    return RunFiles(
        report=path.with_name(name + ".json"),
        recording=path.with_name(name + ".mcap"),
        telemetry=path.with_name(name + ".telemetry.csv"),
        tree=path.with_name(name + ".tree.jsonl"),
    )
