"""Recording a run's tree for replay: a JSON-lines file of per-tick node statuses.

The file (`<run>.tree.jsonl`, beside the run report `<run>.json` and the drivers' telemetry
`<run>.telemetry.csv`) holds one JSON object per line:

    {"type": "tree", "version": 1, "rows": [{"id": ..., "name": ..., "depth": 0, "kind": ...}]}
    {"type": "tick", "tick": 1, "t": 0.05, "status": "RSIII", "q": [0.0, 0.78, 0.0], "gripper": 1.0}

A "tree" line describes the panel rows (pre-order); each "tick" line that follows gives the
statuses of those rows as one letter each (R running, S success, F failure, I idle/invalid), in
row order, at robot time t (s), plus the joint angles (rad) and gripper opening (0..1) when the
snapshot carried a robot status. A new "tree" line starts a new tree (rows are re-read).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from arborist.view.snapshot import read_snapshot
from arborist.view.tree_panel import (
    STATUS_LETTERS,
    TreeLayout,
    normalise_status,
    resolve_statuses,
    statuses_from_root,
)

FORMAT_VERSION = 1


@dataclass(frozen=True)
class RunFiles:
    """The files of one recorded run, named after its report."""

    report: Path
    telemetry: Path
    tree: Path


def run_files(run: str | Path) -> RunFiles:
    """File names of a run from its report path or stem: runs/sort-0(.json) -> runs/sort-0.*."""
    path = Path(run)
    name = path.name
    for suffix in (".tree.jsonl", ".telemetry.csv", ".json"):
        if name.endswith(suffix):
            name = name[: -len(suffix)]
            break
    stem = path.with_name(name)
    return RunFiles(
        report=stem.with_name(name + ".json"),
        telemetry=stem.with_name(name + ".telemetry.csv"),
        tree=stem.with_name(name + ".tree.jsonl"),
    )


class TreeRecorder:
    """A mission tick observer that appends each tick's node statuses to a JSON-lines file.

    Writes go through a buffered file; close() (called by the run at its end) flushes it.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] | None = self.path.open("w", encoding="utf-8")
        self._root: Any = None
        self._layout: TreeLayout | None = None
        self.ticks = 0

    def __call__(self, snapshot: Any) -> None:
        """Record one tick snapshot (see arborist.view.snapshot for the fields read)."""
        if self._file is None:
            raise ValueError(f"{self.path}: recorder is closed")
        view = read_snapshot(snapshot)
        if view.root is not None and view.root is not self._root:
            self.write_layout(TreeLayout.from_root(view.root))
            self._root = view.root
        if self._layout is None:
            return
        if view.statuses is not None:
            statuses = resolve_statuses(self._layout, view.statuses)
        elif view.root is not None:
            statuses = statuses_from_root(view.root)
        else:
            statuses = {}
        letters = "".join(
            STATUS_LETTERS[normalise_status(statuses.get(row.id))] for row in self._layout.rows
        )
        self.ticks += 1
        record: dict[str, Any] = {"type": "tick", "tick": self.ticks, "status": letters}
        tick = getattr(snapshot, "tick", None)
        if isinstance(tick, int):
            record["tick"] = tick
        if view.time_s is not None:
            record["t"] = round(view.time_s, 6)
        if view.q_rad is not None:
            record["q"] = [round(float(v), 7) for v in view.q_rad]
        if view.gripper_opening is not None:
            record["gripper"] = round(view.gripper_opening, 4)
        self._file.write(json.dumps(record, separators=(",", ":")) + "\n")

    def write_layout(self, layout: TreeLayout) -> None:
        """Start a (new) tree: the rows that following tick lines refer to."""
        if self._file is None:
            raise ValueError(f"{self.path}: recorder is closed")
        self._layout = layout
        header = {"type": "tree", "version": FORMAT_VERSION, "rows": layout.to_json()}
        self._file.write(json.dumps(header, separators=(",", ":")) + "\n")

    def close(self) -> None:
        """Flush and close the file."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> TreeRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
