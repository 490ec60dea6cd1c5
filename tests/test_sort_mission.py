"""The sorting mission end to end on the simulator (the real firmware core in the loop), run
through the testing kit (arborist.testing) with the installed plugins (the default registry).

Runs are shared across asserts (module fixtures) to keep the file fast: three seeded default
worlds and one world with every failure path scripted. The other missions, the mock device and
the refused world each run once, through the kit's `arborist_mission` fixture.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from arborist.plugins.sorting import SortingError

from arborist.mission import default_registry, validate_mission
from arborist.testing import MissionHarness
from arborist.weighing import classify

ROOT = Path(__file__).resolve().parents[1]
SORT = ROOT / "missions" / "sort.yaml"
FAULTS_WORLD = ROOT / "missions" / "worlds" / "faults" / "all_faults.yaml"
CLASSES = {"light": (0.0, 100.0), "heavy": (100.0, 1000.0)}
SEEDS = (0, 1, 2)


def finished_run(tmp_path_factory, **options) -> MissionHarness:
    """missions/sort.yaml run to its end on the sim; the harness is closed, its report kept."""
    report = tmp_path_factory.mktemp("runs") / "report.json"
    with MissionHarness(SORT, device="sim", report_path=report, **options) as h:
        h.run_until_done()
    return h


@pytest.fixture(scope="module")
def sorted_runs(tmp_path_factory):
    return {seed: finished_run(tmp_path_factory, seed=seed) for seed in SEEDS}


@pytest.fixture(scope="module")
def fault_run(tmp_path_factory):
    return finished_run(tmp_path_factory, world=FAULTS_WORLD)


def by_truth(h):
    """The run report's object records (as JSON data) by the world's name for the object."""
    return {o["truth"]["object"]: o for o in h.report.to_dict()["objects"] if "truth" in o}


def failures(h, name):
    return [f["reason"] for f in by_truth(h)[name]["failures"]]


@pytest.mark.parametrize("seed", SEEDS)
def test_every_object_lands_in_the_bin_its_rules_select(sorted_runs, seed):
    h = sorted_runs[seed]
    h.assert_outcome("success")
    objects = by_truth(h)
    assert len(objects) == 6
    for name, entry in objects.items():
        truth = entry["truth"]
        expected = f"bin-{truth['colour']}-{classify(truth['mass_g'], CLASSES)}"
        h.assert_object(entry["id"], done={"placed": True, "bin": expected, "object": name})
        assert entry["failures"] == [], (name, entry)


@pytest.mark.parametrize("seed", SEEDS)
def test_weighing_with_load_cell_noise_classifies_correctly(sorted_runs, seed):
    h = sorted_runs[seed]
    for entry in by_truth(h).values():
        measured, truth = entry["measured"], entry["truth"]
        assert abs(measured["mass_g"] - truth["mass_g"]) < 10.0, entry
        h.assert_object(entry["id"], measured={"weight_class": classify(truth["mass_g"], CLASSES)})


def test_report_entries_hold_detection_decision_and_release(sorted_runs):
    h = sorted_runs[0]
    for entry in h.report.to_dict()["objects"]:
        h.assert_object(
            entry["id"],
            detected={"colour": entry["truth"]["colour"]},
            decided={"bin": entry["done"]["bin"]},
        )
        x, y, _ = entry["detected"]["position_m"]
        tx, ty = entry["truth"]["position_m"]
        assert abs(x - tx) < 0.005 and abs(y - ty) < 0.005
        assert len(entry["done"]["released_at_m"]) == 3


def test_a_sort_cycle_stays_within_a_few_seconds_of_robot_time(sorted_runs):
    duration_s = sorted_runs[0].report.duration_s
    assert duration_s < 6 * 6.0, duration_s


def test_faults_are_handled_in_the_tree_and_the_mission_goes_on(fault_run):
    h = fault_run
    h.assert_outcome("success")
    h.assert_object(by_truth(h)["green-light"]["id"], done={"placed": True})
    assert failures(h, "green-light") == []


def test_a_slipped_object_is_reported_dropped_then_picked_again(fault_run):
    h = fault_run
    assert any(r.startswith("object dropped") for r in failures(h, "yellow-light"))
    entry = by_truth(h)["yellow-light"]
    h.assert_object(entry["id"], done={"placed": True, "bin": "bin-yellow-light"})


def test_a_nudged_object_makes_the_grasp_miss_and_the_retry_finds_it(fault_run):
    h = fault_run
    assert failures(h, "green-heavy")[0].startswith("grasp missed")
    h.assert_object(by_truth(h)["green-heavy"]["id"], done={"bin": "bin-green-heavy"})


def test_an_object_taken_away_is_not_found(fault_run):
    h = fault_run
    entry = by_truth(h)["blue-light"]
    assert [f["node"] for f in entry["failures"]] == ["grasp", "locate"]
    first, second = entry["failures"]
    assert first["reason"].startswith("grasp missed")
    assert second["reason"].startswith("object not found") and second["attempts"] == 2
    h.assert_object(entry["id"], done={"placed": False})
    assert "not found" in entry["done"]["reason"]


def test_the_report_lists_the_failure_codes_per_object(fault_run):
    objects = by_truth(fault_run)
    assert objects["blue-light"]["codes"] == ["grasp_missed", "not_found"]
    assert [f["code"] for f in objects["blue-light"]["failures"]] == ["grasp_missed", "not_found"]
    assert objects["blue-heavy"]["codes"] == ["unreachable"]
    assert objects["red-light"]["codes"] == ["unknown_colour"]
    assert "dropped" in objects["yellow-light"]["codes"]
    assert objects["green-light"]["codes"] == []


def test_an_object_out_of_reach_fails_with_the_kinematics_reason(fault_run):
    h = fault_run
    entry = by_truth(h)["blue-heavy"]
    # Each retry locates the object afresh (camera noise), so the distance in the reason may
    # differ in its last digit between attempts: the same failure, counted over the entries.
    failures = entry["failures"]
    for failure in failures:
        assert failure["reason"].startswith("unreachable") and "exceeds reach" in failure["reason"]
        assert failure["node"] == "approach"
    assert sum(f.get("attempts", 1) for f in failures) == 3
    assert "measured" not in entry


def test_an_unknown_colour_is_not_picked(fault_run):
    h = fault_run
    assert failures(h, "red-light") == [
        "unknown colour 'red': the sorting rules sort yellow, green, blue"
    ]
    entry = by_truth(h)["red-light"]
    h.assert_object(entry["id"], detected={"colour": "red"})
    assert "measured" not in entry


def test_the_sort_mission_runs_on_the_mock_device(arborist_mission):
    h = arborist_mission(SORT, device="mock", seed=3)
    h.run_until_done()
    h.assert_outcome("success")
    placed = [o for o in h.report.to_dict()["objects"] if o["done"]["placed"]]
    assert len(placed) == 6


def test_every_shipped_mission_validates():
    registry = default_registry()
    missions = [ROOT / "missions" / "sort.yaml", ROOT / "missions" / "track.yaml"]
    missions += sorted((ROOT / "missions" / "skills").glob("*.yaml"))
    for path in missions:
        _, issues = validate_mission(path, registry)
        assert issues == [], (path, [str(i) for i in issues])


@pytest.mark.parametrize("path", sorted((ROOT / "missions" / "skills").glob("*.yaml")))
def test_single_skill_missions_run(arborist_mission, path):
    h = arborist_mission(path, device="sim")
    h.run_until_done()
    h.assert_outcome("success")


def test_track_follows_a_moving_object(arborist_mission):
    h = arborist_mission(ROOT / "missions" / "track.yaml", device="sim")
    h.run_until_done()
    h.assert_outcome("success")
    (entry,) = h.report.to_dict()["objects"]
    assert entry["truth"]["object"] == "yellow-light"
    assert entry["done"]["mean_error_mm"] < 5.0 and entry["done"]["max_error_mm"] < 15.0


def test_a_world_override_without_the_rules_bins_stops_before_anything_moves(
    arborist_mission, tmp_path
):
    moving = ROOT / "missions" / "worlds" / "moving.yaml"
    reason = "bin 'bin-yellow-light' is not in world 'moving'"
    report_path = tmp_path / "moving.json"
    with pytest.raises(SortingError, match=reason):
        arborist_mission(SORT, device="sim", world=moving, report_path=report_path)
    report = json.loads(report_path.read_text(encoding="utf-8"))
    assert report["outcome"] == "error"
    assert reason in report["reason"]
    assert report["ticks"] == 0


def test_an_empty_table_fails_detection_with_the_count(arborist_mission):
    empty = ROOT / "missions" / "worlds" / "empty.yaml"
    h = arborist_mission(ROOT / "missions/skills/detect.yaml", device="sim", world=empty)
    h.run_until_done()
    h.assert_outcome("failure", reason_contains="found 0 object(s), expected at least 6")
