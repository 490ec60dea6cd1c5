"""Exporting a run recording as CSV files for spreadsheets.

telemetry.csv      every state exchange, the same columns as the drivers' telemetry CSV
                   (time_s, sp0_rad.., q0_rad.., qd0_rad_s.., tau0_nm.., gripper_opening, flags)
tree_events.csv    tick, t_s, node, name, type, where, status, object: each status change
object_events.csv  t_s, object, event, fields (JSON): the report's calls about objects
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from arborist.drivers.telemetry import write_csv
from arborist.recording.reader import RunLog
from arborist.recording.timeline import object_at

TREE_COLUMNS = ("tick", "t_s", "node", "name", "type", "where", "status", "object")
OBJECT_COLUMNS = ("t_s", "object", "event", "fields")


def export_csv(log: RunLog, folder: str | Path) -> list[Path]:
    """Write the three CSV files into `folder` (created); returns their paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = [write_csv(folder / "telemetry.csv", log.telemetry)]
    tree = folder / "tree_events.csv"
    with tree.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(TREE_COLUMNS)
        for event in log.tree_events:
            node = log.layout[event.node]
            writer.writerow(
                (
                    event.tick,
                    repr(event.t_s),
                    event.node,
                    node.get("name", ""),
                    node.get("type", ""),
                    node.get("where", ""),
                    event.status,
                    object_at(log.current_object, event.t_s) or "",
                )
            )
    written.append(tree)
    objects = folder / "object_events.csv"
    with objects.open("w", newline="", encoding="utf-8") as file:
        writer = csv.writer(file)
        writer.writerow(OBJECT_COLUMNS)
        for event in log.object_events:
            fields = json.dumps(event["fields"], separators=(",", ":"), sort_keys=True)
            writer.writerow((repr(float(event["t_s"])), event["object"], event["event"], fields))
    written.append(objects)
    return written
