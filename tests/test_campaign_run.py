"""Campaigns end to end on the simulator: a local Dask cluster of 2 workers, the rows it stores,
resuming after an interruption, determinism, the injected failure rate within its confidence
interval, and a worst case re-run with its printed command."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from arborist.campaign import CampaignSpec, ResultStore, run_campaign, wilson_interval
from arborist.cli import main

ROOT = Path(__file__).resolve().parents[1]
MISSION = "missions/sort.yaml"
WORLD = "tests/data/campaign_world.yaml"
FAULTS = "tests/data/campaign_faults.yaml"  # slip p=0.3 per object, lose_device p=0.3 per case
SEEDS = range(20)
LOSE_DEVICE_P = 0.3


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the mission, world and mix paths are written relative to it


def _spec() -> CampaignSpec:
    return CampaignSpec.build(MISSION, seeds=SEEDS, worlds=[WORLD], faults=FAULTS)


@pytest.fixture(scope="module")
def cluster_run(tmp_path_factory: pytest.TempPathFactory):
    """The campaign on a local cluster of 2 worker processes (closed when it returns)."""
    import os

    here = os.getcwd()
    os.chdir(ROOT)
    try:
        folder = tmp_path_factory.mktemp("cluster")
        return run_campaign(_spec(), folder, workers=2)
    finally:
        os.chdir(here)


def test_a_cluster_campaign_stores_one_row_per_case_and_per_object(cluster_run) -> None:
    spec = _spec()
    assert cluster_run.ran == len(SEEDS) and cluster_run.skipped == 0
    cases, objects = cluster_run.cases, cluster_run.objects
    assert [c["key"] for c in cases] == [c.key for c in spec.cases()]
    assert [c["seed"] for c in cases] == list(SEEDS)
    assert len(objects) == 2 * len(SEEDS)
    assert {o["object"] for o in objects} == {"yellow-light", "blue-heavy"}
    for case in cases:
        faults = json.loads(case["faults"])
        assert case["fault_kinds"] == sorted({f["kind"] for f in faults})
        mine = [o for o in objects if o["key"] == case["key"]]
        if "lose_device" in case["fault_kinds"]:
            # the device is lost a few seconds in: the run is an error, the objects unsorted
            assert (case["outcome"], case["case_code"]) == ("error", "device_disconnected")
            assert not case["success"] and case["objects_wrong"] >= 1
        else:
            # slips are retried: every object ends in its bin, weighed within a few grams
            assert case["outcome"] == "success" and case["success"], case
            assert all(o["final_bin"] == o["expected_bin"] for o in mine)
            assert all(abs(o["mass_error_g"]) < 10 and o["placement_error_m"] < 0.01 for o in mine)
            slipped = [f["object"] for f in faults if f["kind"] == "slip"]
            failed = [o["object"] for o in mine if o["codes"]]
            assert sorted(failed) == sorted(slipped)  # a failure is recorded exactly on them
    # the rows on disk are those the run returned
    stored, _ = ResultStore(cluster_run.folder).rows()
    assert stored == cases


def test_the_injected_failure_rate_lies_within_its_confidence_interval(cluster_run) -> None:
    lost = [c for c in cluster_run.cases if c["case_code"] == "device_disconnected"]
    low, high = wilson_interval(len(lost), len(cluster_run.cases))
    assert low <= LOSE_DEVICE_P <= high, (len(lost), low, high)
    summary = cluster_run.summary()
    assert summary.by_fault["lose_device"].successes == 0
    assert summary.reasons["device_disconnected"] == len(lost)
    assert summary.success.trials == len(SEEDS)


def test_an_interrupted_campaign_resumes_and_gives_the_same_rows(cluster_run, tmp_path) -> None:
    stop_after = 7

    def interrupt(record: dict) -> None:
        if record["case"]["index"] == stop_after - 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(_spec(), tmp_path, workers=0, on_case=interrupt)
    assert len(ResultStore(tmp_path).done_keys()) == stop_after  # stored before it stopped
    (tmp_path / "cases" / ".half-written.parquet.tmp").write_bytes(b"PAR1 torn")  # a killed write

    resumed = run_campaign(_spec(), tmp_path, workers=0)
    assert (resumed.ran, resumed.skipped) == (len(SEEDS) - stop_after, stop_after)
    # in this process, in two goes, the same rows as the 2-worker cluster: deterministic by seed
    assert resumed.cases == cluster_run.cases
    assert resumed.objects == cluster_run.objects
    again = run_campaign(_spec(), tmp_path, workers=0)
    assert again.ran == 0 and again.cases == cluster_run.cases


def test_a_worst_case_rerun_with_its_printed_command_ends_the_same(
    cluster_run, tmp_path, capsys
) -> None:
    summary = cluster_run.summary()
    worst = summary.worst[0]
    assert not worst["success"] and worst["command"] in "\n".join(summary.lines())
    row = next(c for c in cluster_run.cases if c["key"] == worst["key"])
    argv = shlex.split(worst["command"])
    assert argv[:2] == ["arborist", "run"] and "--faults" in argv
    report = tmp_path / "worst.json"
    status = main([*argv[1:], "--no-view", "--report", str(report)])
    written = json.loads(report.read_text())
    assert status == 3  # a device error, as in the campaign
    assert (written["outcome"], written["reason"]) == (row["outcome"], row["reason"])
    assert written["duration_s"] == row["duration_s"] and written["ticks"] == row["ticks"]
    assert written["campaign_faults"] == json.loads(row["faults"])

    # and a case that slipped and recovered: the same retries, to the tick
    slipped = next(c for c in cluster_run.cases if c["success"] and c["codes"])
    argv = shlex.split(slipped["command"])
    assert main([*argv[1:], "--no-view", "--report", str(report)]) == 0
    written = json.loads(report.read_text())
    assert written["ticks"] == slipped["ticks"]
    failures = [f["node"] for o in written["objects"] for f in o["failures"]]
    assert len(failures) == len(slipped["codes"])
