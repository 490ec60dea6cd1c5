"""The sorting mission end to end on the simulator (the real firmware core in the loop).

Runs are shared across asserts (module fixtures) to keep the file fast: three seeded default
worlds, one world with every failure path scripted, and the mock device.
"""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

import pytest

from arborist.drivers import connect
from arborist.mission import builtin_registry, default_registry, run_mission, validate_mission
from arborist.weighing import classify

ROOT = Path(__file__).resolve().parents[1]
SORT = ROOT / "missions" / "sort.yaml"
FAULTS_WORLD = ROOT / "missions" / "worlds" / "faults" / "all_faults.yaml"
CLASSES = {"light": (0.0, 100.0), "heavy": (100.0, 1000.0)}
SEEDS = (0, 1, 2)


def skills_registry():
    """The default registry, or one built from pyproject's entry points when the installed
    metadata predates them (before the next `pip install -e .`)."""
    registry = default_registry()
    if registry.get("detect") is not None:
        return registry
    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    registry = builtin_registry()
    for name, module in data["project"]["entry-points"]["arborist.plugins"].items():
        registry.register(importlib.import_module(module), name)
    return registry


def _connect(device, mission, seed, realtime):
    return connect(device, seed=seed, realtime=realtime)


def run(tmp_path_factory, mission=SORT, **options):
    report = tmp_path_factory.mktemp("runs") / "report.json"
    result = run_mission(
        mission, registry=skills_registry(), report_path=report, view=False, connect=_connect,
        **options,
    )  # fmt: skip
    return result, result.report.to_dict()


@pytest.fixture(scope="module")
def sorted_runs(tmp_path_factory):
    return {seed: run(tmp_path_factory, seed=seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def fault_run(tmp_path_factory):
    return run(tmp_path_factory, world=FAULTS_WORLD)


def by_truth(report):
    return {o["truth"]["object"]: o for o in report["objects"] if "truth" in o}


@pytest.mark.parametrize("seed", SEEDS)
def test_every_object_lands_in_the_bin_its_rules_select(sorted_runs, seed):
    result, report = sorted_runs[seed]
    assert result.outcome == "success", result.reason
    objects = by_truth(report)
    assert len(objects) == 6
    for name, entry in objects.items():
        truth = entry["truth"]
        expected = f"bin-{truth['colour']}-{classify(truth['mass_g'], CLASSES)}"
        assert entry["done"]["placed"] is True, (name, entry)
        assert entry["done"]["bin"] == expected, (name, entry)
        assert entry["done"]["object"] == name
        assert entry["failures"] == []


@pytest.mark.parametrize("seed", SEEDS)
def test_weighing_with_load_cell_noise_classifies_correctly(sorted_runs, seed):
    _, report = sorted_runs[seed]
    for entry in by_truth(report).values():
        measured, truth = entry["measured"], entry["truth"]
        assert abs(measured["mass_g"] - truth["mass_g"]) < 10.0, entry
        assert measured["weight_class"] == classify(truth["mass_g"], CLASSES)


def test_report_entries_hold_detection_decision_and_release(sorted_runs):
    _, report = sorted_runs[0]
    for entry in report["objects"]:
        assert entry["detected"]["colour"] == entry["truth"]["colour"]
        x, y, _ = entry["detected"]["position_m"]
        tx, ty = entry["truth"]["position_m"]
        assert abs(x - tx) < 0.005 and abs(y - ty) < 0.005
        assert entry["decided"]["bin"] == entry["done"]["bin"]
        assert len(entry["done"]["released_at_m"]) == 3


def test_a_sort_cycle_stays_within_a_few_seconds_of_robot_time(sorted_runs):
    _, report = sorted_runs[0]
    assert report["duration_s"] < 6 * 6.0, report["duration_s"]


def failures(report, name):
    return [f["reason"] for f in by_truth(report)[name]["failures"]]


def test_faults_are_handled_in_the_tree_and_the_mission_goes_on(fault_run):
    result, report = fault_run
    assert result.outcome == "success", result.reason
    assert by_truth(report)["green-light"]["done"]["placed"] is True
    assert failures(report, "green-light") == []


def test_a_slipped_object_is_reported_dropped_then_picked_again(fault_run):
    _, report = fault_run
    assert any(r.startswith("object dropped") for r in failures(report, "yellow-light"))
    done = by_truth(report)["yellow-light"]["done"]
    assert done["placed"] is True and done["bin"] == "bin-yellow-light"


def test_a_nudged_object_makes_the_grasp_miss_and_the_retry_finds_it(fault_run):
    _, report = fault_run
    assert failures(report, "green-heavy")[0].startswith("grasp missed")
    assert by_truth(report)["green-heavy"]["done"]["bin"] == "bin-green-heavy"


def test_an_object_taken_away_is_not_found(fault_run):
    _, report = fault_run
    entries = by_truth(report)["blue-light"]["failures"]
    assert [f["node"] for f in entries] == ["grasp", "locate"]
    assert entries[0]["reason"].startswith("grasp missed")
    assert entries[1]["reason"].startswith("object not found") and entries[1]["attempts"] == 2
    done = by_truth(report)["blue-light"]["done"]
    assert done["placed"] is False and "not found" in done["reason"]


def test_an_object_out_of_reach_fails_with_the_kinematics_reason(fault_run):
    _, report = fault_run
    (entry,) = by_truth(report)["blue-heavy"]["failures"]
    assert entry["reason"].startswith("unreachable") and "exceeds reach" in entry["reason"]
    assert entry["node"] == "approach" and entry["attempts"] == 3
    assert "measured" not in by_truth(report)["blue-heavy"]


def test_an_unknown_colour_is_not_picked(fault_run):
    _, report = fault_run
    assert failures(report, "red-light") == [
        "unknown colour 'red': the sorting rules sort yellow, green, blue"
    ]
    entry = by_truth(report)["red-light"]
    assert entry["detected"]["colour"] == "red" and "measured" not in entry


def test_the_sort_mission_runs_on_the_mock_device(tmp_path_factory):
    result, report = run(tmp_path_factory, device="mock", seed=3)
    assert result.outcome == "success", result.reason
    placed = [o for o in report["objects"] if o["done"]["placed"]]
    assert len(placed) == 6


def test_every_shipped_mission_validates():
    registry = skills_registry()
    missions = [ROOT / "missions" / "sort.yaml", ROOT / "missions" / "track.yaml"]
    missions += sorted((ROOT / "missions" / "skills").glob("*.yaml"))
    for path in missions:
        _, issues = validate_mission(path, registry)
        assert issues == [], (path, [str(i) for i in issues])


@pytest.mark.parametrize("path", sorted((ROOT / "missions" / "skills").glob("*.yaml")))
def test_single_skill_missions_run(tmp_path_factory, path):
    result, _ = run(tmp_path_factory, mission=path)
    assert result.outcome == "success", result.reason


def test_track_follows_a_moving_object(tmp_path_factory):
    result, report = run(tmp_path_factory, mission=ROOT / "missions" / "track.yaml")
    assert result.outcome == "success", result.reason
    (entry,) = report["objects"]
    assert entry["truth"]["object"] == "yellow-light"
    assert entry["done"]["mean_error_mm"] < 5.0 and entry["done"]["max_error_mm"] < 15.0


def test_a_world_override_without_the_rules_bins_stops_before_anything_moves(tmp_path_factory):
    moving = ROOT / "missions" / "worlds" / "moving.yaml"
    result, report = run(tmp_path_factory, world=moving)
    assert result.outcome == "error"
    assert "bin 'bin-yellow-light' is not in world 'moving'" in result.reason
    assert report["ticks"] == 0


def test_an_empty_table_fails_detection_with_the_count(tmp_path_factory):
    empty = ROOT / "missions" / "worlds" / "empty.yaml"
    result, _ = run(tmp_path_factory, mission=ROOT / "missions/skills/detect.yaml", world=empty)
    assert result.outcome == "failure"
    assert "found 0 object(s), expected at least 6" in result.reason
