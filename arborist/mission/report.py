"""The JSON run report: outcome, timing, per-object records and node status counts.

Skills record what happened to each object through `context.report`:

    context.report.detected("obj-3", colour="green", position_m=[0.12, 0.05, 0.0])
    context.report.measured("obj-3", mass_g=48.2)
    context.report.decided("obj-3", bin="green-heavy")
    context.report.done("obj-3", placed_at_m=[...])
    context.report.failed("obj-3", "grasp slipped", node="grasp")

Each call stamps the robot time (`t_s`) and merges the fields into that stage of the object.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

OUTCOMES = ("success", "failure", "timeout", "interrupted", "error", "invalid")
STAGES = ("detected", "measured", "decided", "done")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return repr(value)


class RunReport:
    """Collects a run's record; `to_dict()` is the JSON document, `write(path)` saves it."""

    def __init__(self, mission: str, device: str, seed: int, clock: Callable[[], float]):
        self.mission = mission
        self.device = device
        self.seed = seed
        self.clock = clock
        self.outcome = "error"
        self.reason = ""
        self.start_s = 0.0
        self.duration_s = 0.0
        self.ticks = 0
        self.objects: dict[str, dict[str, Any]] = {}
        self.log: list[dict[str, Any]] = []
        self.node_status_counts: list[dict[str, Any]] = []
        self.errors: list[str] = []
        self.extra: dict[str, Any] = {}
        #: called as listener(event, object_id, fields) for every object call (the recording)
        self.listeners: list[Callable[[str, str, dict[str, Any]], None]] = []

    def _now(self) -> float:
        try:
            return round(float(self.clock()) - self.start_s, 6)
        except Exception:  # the clock is the robot; a dead robot must not lose the report
            return math.nan

    def object(self, object_id: str) -> dict[str, Any]:
        """The record of one object (created on first use)."""
        key = str(object_id)
        if key not in self.objects:
            self.objects[key] = {"id": key, "failures": []}
        return self.objects[key]

    def _stage(self, stage: str, object_id: str, fields: dict[str, Any]) -> None:
        record = self.object(object_id)
        entry = record.setdefault(stage, {})
        entry.update(fields)
        entry["t_s"] = self._now()
        for listener in self.listeners:
            listener(stage, str(object_id), {**fields, "t_s": entry["t_s"]})

    def detected(self, object_id: str, **fields: Any) -> None:
        """What vision saw: colour, position (m), size..."""
        self._stage("detected", object_id, fields)

    def measured(self, object_id: str, **fields: Any) -> None:
        """What was measured: mass (g), ..."""
        self._stage("measured", object_id, fields)

    def decided(self, object_id: str, **fields: Any) -> None:
        """What was decided: the bin, the rule that chose it..."""
        self._stage("decided", object_id, fields)

    def done(self, object_id: str, **fields: Any) -> None:
        """What was finally done with the object."""
        self._stage("done", object_id, fields)

    def failed(self, object_id: str, reason: str, **fields: Any) -> None:
        """A failure while handling the object (there may be several, e.g. retried grasps)."""
        failure = {"reason": reason, "t_s": self._now(), **fields}
        self.object(object_id)["failures"].append(failure)
        for listener in self.listeners:
            listener("failed", str(object_id), failure)

    def note(self, message: str, **fields: Any) -> None:
        """A line in the run log, stamped with robot time."""
        self.log.append({"t_s": self._now(), "message": message, **fields})

    def to_dict(self) -> dict[str, Any]:
        """The report as JSON-ready data."""
        return _jsonable(
            {
                "mission": self.mission,
                "device": self.device,
                "seed": self.seed,
                "outcome": self.outcome,
                "reason": self.reason,
                "duration_s": self.duration_s,
                "ticks": self.ticks,
                "objects": list(self.objects.values()),
                "nodes": self.node_status_counts,
                "log": self.log,
                "errors": self.errors,
                **self.extra,
            }
        )

    def write(self, path: str | Path) -> Path:
        """Write the JSON report atomically (creating folders); returns the path.

        Raises arborist.mission.runfiles.RunFileError (an OSError) naming the file when it
        cannot be written: a folder in the way, a folder that cannot be made, a full disk.
        """
        from arborist.mission.runfiles import write_atomic

        return write_atomic(path, json.dumps(self.to_dict(), indent=2) + "\n")
