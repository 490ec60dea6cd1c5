"""The results store: Parquet part files written as cases finish, read back for resuming.

    runs/campaign-sort/
      campaign.json              what the campaign runs (mission, its hash, seeds, worlds, ...)
      cases/part-*.parquet       one row per case
      objects/part-*.parquet     one row per case and world object

Finished cases are buffered and written as a new part file every `flush_rows` cases or
`flush_s` seconds (and when the campaign stops, also on Ctrl-C); each part is written under a
hidden name and renamed, so a killed campaign leaves only whole parts behind and loses at most
the cases of the part being written. `done_keys()` lists the cases already stored: a resumed
campaign skips them. Rows are read back sorted by the case index. Reading and writing go
through pyarrow.
"""

from __future__ import annotations

import json
import time
import uuid
from pathlib import Path
from typing import Any

from arborist.campaign.errors import require

__all__ = ["ResultStore", "case_schema", "object_schema"]

_COORDS = [
    ("key", "string"),
    ("index", "int64"),
    ("seed", "int64"),
    ("world", "string"),
    ("faults", "string"),
    ("params", "string"),
]
_CASE = [
    ("mission", "string"),
    ("device", "string"),
    ("fault_kinds", "list"),
    ("outcome", "string"),
    ("reason", "string"),
    ("success", "bool"),
    ("case_code", "string"),
    ("case_node", "string"),
    ("codes", "list"),
    ("duration_s", "float64"),
    ("ticks", "int64"),
    ("objects", "int64"),
    ("objects_correct", "int64"),
    ("objects_wrong", "int64"),
    ("command", "string"),
]
_OBJECT = [
    ("object", "string"),
    ("colour", "string"),
    ("true_mass_g", "float64"),
    ("measured_mass_g", "float64"),
    ("mass_error_g", "float64"),
    ("expected_bin", "string"),
    ("final_state", "string"),
    ("final_bin", "string"),
    ("correct", "bool"),
    ("placement_error_m", "float64"),
    ("cycle_s", "float64"),
    ("codes", "list"),
    ("nodes", "list"),
]


def _schema(columns: list[tuple[str, str]]) -> Any:
    require("pyarrow")
    import pyarrow as pa

    types = {
        "string": pa.string(),
        "int64": pa.int64(),
        "float64": pa.float64(),
        "bool": pa.bool_(),
        "list": pa.list_(pa.string()),
    }
    return pa.schema([(name, types[kind]) for name, kind in columns])


def case_schema() -> Any:
    """The Arrow schema of the cases table."""
    return _schema(_COORDS + _CASE)


def object_schema() -> Any:
    """The Arrow schema of the objects table."""
    return _schema(_COORDS + _OBJECT)


class ResultStore:
    """A campaign's folder of results; see the module docstring."""

    def __init__(self, folder: str | Path, *, flush_rows: int = 64, flush_s: float = 5.0):
        self.folder = Path(folder)
        self.flush_rows = flush_rows
        self.flush_s = flush_s
        self._cases: list[dict] = []
        self._objects: list[dict] = []
        self._last_flush = time.monotonic()
        self.parts_written = 0

    # ---------------------------------------------------------------- writing
    def write_manifest(self, description: dict[str, Any]) -> None:
        """Record what the campaign runs (campaign.json), replacing an earlier manifest."""
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / "campaign.json"
        tmp = self.folder / ".campaign.json.tmp"
        tmp.write_text(json.dumps(description, indent=2, default=str) + "\n", encoding="utf-8")
        tmp.replace(path)

    def add(self, record: dict[str, Any]) -> None:
        """Buffer one finished case ({'case': row, 'objects': rows}); flush when due."""
        self._cases.append(record["case"])
        self._objects.extend(record["objects"])
        due = time.monotonic() - self._last_flush >= self.flush_s
        if len(self._cases) >= self.flush_rows or due:
            self.flush()

    def flush(self) -> None:
        """Write the buffered cases as one part file per table (nothing when empty)."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        self._last_flush = time.monotonic()
        if not self._cases:
            return
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        # objects first: a part of cases is the mark that the case is stored whole
        for table, rows, schema in (
            ("objects", self._objects, object_schema()),
            ("cases", self._cases, case_schema()),
        ):
            folder = self.folder / table
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{name}.tmp"
            pq.write_table(pa.Table.from_pylist(rows, schema=schema), tmp)
            tmp.replace(folder / name)
        self._cases, self._objects = [], []
        self.parts_written += 1

    # ---------------------------------------------------------------- reading
    def _read(self, table: str, schema: Any) -> Any:
        import pyarrow.parquet as pq

        parts = sorted((self.folder / table).glob("part-*.parquet"))
        if not parts:
            return schema.empty_table()
        return pq.ParquetDataset(parts, schema=schema).read()

    def done_keys(self) -> set[str]:
        """Keys of the cases already stored (whole: their case row is written)."""
        return set(self._read("cases", case_schema()).column("key").to_pylist())

    def rows(self, keys: set[str] | None = None) -> tuple[list[dict], list[dict]]:
        """(case rows, object rows) sorted by case index (then object order), only those of
        `keys` when given; a case stored twice (two runs racing) is read once."""
        cases = self._read("cases", case_schema()).to_pylist()
        objects = self._read("objects", object_schema()).to_pylist()
        seen: set[str] = set()
        kept = []
        for row in sorted(cases, key=lambda r: r["index"]):
            if row["key"] in seen or (keys is not None and row["key"] not in keys):
                continue
            seen.add(row["key"])
            kept.append(row)
        picked = sorted(
            (
                (row["index"], position, row)
                for position, row in enumerate(objects)
                if row["key"] in seen
            ),
            key=lambda t: (t[0], t[1]),
        )
        return kept, _dedupe_objects([row for _, _, row in picked])


def _dedupe_objects(rows: list[dict]) -> list[dict]:
    """One row per (case key, object), the first stored."""
    seen: set[tuple[str, str]] = set()
    out = []
    for row in rows:
        marker = (row["key"], row["object"])
        if marker not in seen:
            seen.add(marker)
            out.append(row)
    return out
