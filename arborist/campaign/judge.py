"""The referee: a finished case's rows, from its run report and the simulated world's truth.

A campaign judges each run from outside, like a referee, so it may read what the arm cannot:
where every object of the simulated world really ended (table, bin, dropped, removed), its true
colour and mass. Per object it records the bin the sorting rules choose for its true colour and
true weight class (`expected_bin`, none for a colour no rule sorts), where it ended, whether
that is right (`correct`; none for an object a fault took off the table), the distance from its
final position to the expected bin's centre (`placement_error_m`), measured minus true mass
(`mass_error_g`), the time since the previous object was finished (`cycle_s`) and the reason
codes of its failures. A case succeeds when the mission's outcome is success and no object is
wrong.

Reason codes: a failure's own `code` when the skill recorded one (report.objects[i]["failures"]
[k]["code"]), else one derived from the failing node's name: '<node>_failed' (`reason_code`).
The referee adds `misplaced` (in another bin, no failure recorded) and `not_sorted` (left out of
its bin with no failure recorded); a case that did not end in success gets a case code: the
outcome's (`timeout`, `interrupted`), the error type's for an error (`device_disconnected`), or
the failing leaf's reason code.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

__all__ = ["judge", "reason_code"]


def _slug(text: str) -> str:
    snake = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", str(text))
    return re.sub(r"[^a-z0-9]+", "_", snake.lower()).strip("_") or "unknown"


def reason_code(failure: dict[str, Any]) -> str:
    """The machine-readable reason of one failure record: its `code` if it has one, else
    '<node>_failed' from the node that recorded it (the one place codes are derived)."""
    code = failure.get("code")
    if isinstance(code, str) and code.strip():
        return code.strip()
    return f"{_slug(failure.get('node') or 'unknown')}_failed"


def _failed_leaf(outcome: str, run: Any) -> str | None:
    """The name of the leaf whose failure ended a failed run, else None."""
    leaf = run.runner.last_failed_leaf if run.runner is not None else None
    return leaf.name if outcome == "failure" and leaf is not None else None


def _case_code(outcome: str, report: Any, leaf: str | None) -> str | None:
    if outcome == "success":
        return None
    if outcome == "error":
        return _slug(report.extra.get("error_type", "error"))
    if outcome == "failure":
        return reason_code({"node": leaf or "root"})
    return outcome


def _round(value: float | None, digits: int = 6) -> float | None:
    return None if value is None or not math.isfinite(value) else round(float(value), digits)


def _expected_bin(sorting: Any, colour: str, mass_g: float) -> str | None:
    if sorting is None or not sorting.knows(colour):
        return None
    try:
        return sorting.bin_for(colour, sorting.weight_class(mass_g))
    except ValueError:  # SortingError: no rule for that class
        return None


def _records_by_object(report: Any) -> tuple[dict[str, list[dict]], list[dict]]:
    """Report records grouped by the true object they saw, and those that match none."""
    grouped: dict[str, list[dict]] = {}
    unmatched = []
    for record in report.objects.values():
        truth = record.get("truth") or {}
        name = truth.get("object") or (record.get("done") or {}).get("object")
        if name:
            grouped.setdefault(name, []).append(record)
        else:
            unmatched.append(record)
    return grouped, unmatched


def _failures(records: list[dict]) -> tuple[list[str], list[str]]:
    codes, nodes = [], []
    for record in records:
        for failure in record.get("failures", []):
            for _ in range(int(failure.get("attempts", 1))):
                codes.append(reason_code(failure))
                nodes.append(str(failure.get("node") or "unknown"))
    return codes, nodes


def _measured_mass(records: list[dict]) -> float | None:
    masses = [r["measured"]["mass_g"] for r in records if "mass_g" in r.get("measured", {})]
    return float(masses[-1]) if masses else None


def _done_time(records: list[dict]) -> float | None:
    times = [r["done"]["t_s"] for r in records if r.get("done", {}).get("placed")]
    return float(times[-1]) if times else None


def _object_row(obj: Any, records: list[dict], world: Any, sorting: Any) -> dict[str, Any]:
    true_mass_g = obj.mass_kg * 1000.0
    expected = _expected_bin(sorting, obj.colour, true_mass_g)
    final_bin = obj.bin if obj.state == "in_bin" else None
    codes, nodes = _failures(records)
    correct: bool | None = None if obj.state == "removed" else final_bin == expected
    if correct is False and not codes:
        codes.append("misplaced" if final_bin is not None else "not_sorted")
        nodes.append("referee")
    placement = None
    bins = {b.name: b for b in world.bins}
    if expected is not None and obj.state != "removed":
        centre = bins[expected].position_m
        placement = math.hypot(obj.position_m[0] - centre[0], obj.position_m[1] - centre[1])
    measured = _measured_mass(records)
    return {
        "object": obj.name,
        "colour": obj.colour,
        "true_mass_g": _round(true_mass_g, 3),
        "measured_mass_g": _round(measured, 3),
        "mass_error_g": _round(None if measured is None else measured - true_mass_g, 3),
        "expected_bin": expected,
        "final_state": obj.state,
        "final_bin": final_bin,
        "correct": correct,
        "placement_error_m": _round(placement),
        "done_s": _done_time(records),
        "codes": codes,
        "nodes": nodes,
    }


def _add_cycle_times(rows: list[dict], report: Any) -> None:
    """cycle_s: time from the previous placed object (or the first detection) to this one."""
    detected = [r["detected"]["t_s"] for r in report.objects.values() if "detected" in r]
    previous = min(detected) if detected else 0.0
    for row in sorted((r for r in rows if r["done_s"] is not None), key=lambda r: r["done_s"]):
        row["cycle_s"] = _round(row["done_s"] - previous)
        previous = row["done_s"]
    for row in rows:
        row.setdefault("cycle_s", None)
        del row["done_s"]


def judge(case: Any, result: Any, run: Any) -> dict[str, Any]:
    """{'case': one row for the case, 'objects': one row per world object (and per detection
    that matched none)}; every row carries the case's key and coordinates."""
    report = result.report
    resources = run.context.resources if run.context is not None else {}
    world, sorting = resources.get("world"), resources.get("sorting")
    grouped, unmatched = _records_by_object(report)
    rows = []
    if world is not None:
        rows = [_object_row(o, grouped.get(o.name, []), world, sorting) for o in world.objects]
    for record in unmatched:
        codes, nodes = _failures([record])
        rows.append(
            {
                "object": f"<{record['id']}>",
                "colour": (record.get("detected") or {}).get("colour"),
                "true_mass_g": None,
                "measured_mass_g": _round(_measured_mass([record]), 3),
                "mass_error_g": None,
                "expected_bin": None,
                "final_state": "unmatched",
                "final_bin": None,
                "correct": None,
                "placement_error_m": None,
                "done_s": _done_time([record]),
                "codes": codes,
                "nodes": nodes,
            }
        )
    _add_cycle_times(rows, report)
    leaf = _failed_leaf(result.outcome, run)
    case_code = _case_code(result.outcome, report, leaf)
    wrong = sum(1 for r in rows if r["correct"] is False)
    codes = [c for r in rows for c in r["codes"]] + ([case_code] if case_code else [])
    coords = {
        "key": case.key,
        "index": case.index,
        "seed": case.seed,
        "world": case.world,
        "faults": json.dumps(case.faults, sort_keys=True),
        "params": json.dumps(case.params, sort_keys=True),
    }
    case_row = {
        **coords,
        "mission": case.mission,
        "device": case.device,
        "fault_kinds": sorted({f["kind"] for f in case.faults}),
        "outcome": result.outcome,
        "reason": result.reason,
        "success": result.outcome == "success" and wrong == 0,
        "case_code": case_code,
        "case_node": leaf,
        "codes": codes,
        "duration_s": _round(report.duration_s),
        "ticks": int(report.ticks),
        "objects": len(rows),
        "objects_correct": sum(1 for r in rows if r["correct"] is True),
        "objects_wrong": wrong,
        "command": case.command(),
    }
    return {"case": case_row, "objects": [{**coords, **row} for row in rows]}
