"""`arborist campaign`, `arborist run --faults/--set` and the testing kit's campaign(), on the
mock device in this process (the cluster is tested in test_campaign_run.py)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from arborist.cli import main
from arborist.testing import campaign

ROOT = Path(__file__).resolve().parents[1]
MISSION = "missions/sort.yaml"
WORLD = "tests/data/campaign_world.yaml"


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)


def test_the_campaign_command_sweeps_writes_the_page_and_resumes(tmp_path, capsys) -> None:
    argv = ["campaign", MISSION, "--seeds", "0:1", "--worlds", WORLD, "--device", "mock",
            "--set", "grasp.min_opening=0.1,0.15", "--workers", "0", "--out", str(tmp_path),
            "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert "campaign: 2 cases" in err and "ran 2 case(s)" in err
    assert "success: 100.0% (2/2, 95 % CI 34.2%-100.0%)" in out
    assert "by grasp.min_opening:\n  0.1: 100.0% (1/1" in out
    page = (tmp_path / "summary.md").read_text()
    assert "![success rate by grasp.min_opening](success_by_grasp_min_opening.png)" in page
    for png in ("cycle_time.png", "mass_error.png", "success_by_grasp_min_opening.png"):
        assert (tmp_path / png).stat().st_size > 1000
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["cases", "objects"]

    assert main(argv) == 0  # everything is stored: nothing runs again
    out, err = capsys.readouterr()
    assert "ran " not in err and "success: 100.0% (2/2" in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--faults", "tests/data/campaign_world.yaml"], r"campaign_world\.yaml:\d+:\d+: "),
        (["--seeds", "3:3"], "--seeds 3:3: the range holds no seed"),
        (["--worlds", "nowhere/*.yaml"], "--worlds nowhere/\\*.yaml: no world file matches"),
        (["--set", "grasp.min_opening=0.1", "--set", "grasp.min_opening=0.2"], "swept twice"),
        (["--workers", "-1"], "--workers -1"),
        (["--workers", "100000"], r"--workers 100000: this machine has \d+ cores; at most \d+ "),
        (["--seeds", "0:100000000000"], "100000000000 seeds; a campaign runs at most 1000000"),
        (["--sample-seed", "-1"], "argument --sample-seed: must be between 0 and"),
    ],
)
def test_bad_campaign_input_is_one_clear_line_and_exit_2(extra, message, capsys) -> None:
    assert main(["campaign", MISSION, "--seeds", "0:1", "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert "Traceback" not in err


def test_run_with_a_bad_setting_or_mix_moves_nothing(capsys) -> None:
    assert main(["run", MISSION, "--no-view", "--set", "grasp.min_opening=5"]) == 2
    assert "must be <= 1.0" in capsys.readouterr().err
    assert main(["run", MISSION, "--no-view", "--set", "grasp.min_opening=0.1,0.2"]) == 2
    assert "one value per parameter" in capsys.readouterr().err


def test_the_testing_kit_campaign_asserts_rates_and_reasons(tmp_path) -> None:
    result = campaign(MISSION, seeds=range(3), faults={"slip": 0.5}, worlds=[WORLD],
                      device="mock", folder=tmp_path)  # fmt: skip
    assert len(result.cases) == 3 and (tmp_path / "faults.yaml").is_file()
    assert any("slip" in c["fault_kinds"] for c in result.cases)
    result.assert_success_rate(at_least=1.0)  # slips are picked again
    result.assert_reasons(only={"dropped", "grasp_missed", "misplaced"})
    with pytest.raises(AssertionError, match=r"95 % interval's low end >= 90\.0%, got 100\.0%"):
        result.assert_success_rate(at_least=0.9, lower_bound=True)  # 3 cases prove little
    with pytest.raises(AssertionError, match="reasons that must not occur: dropped x") as e:
        result.assert_reasons(absent={"dropped"})
    assert "success: 100.0% (3/3" in str(e.value)

    unplug = {"lose_device": {"probability": 1.0, "at_s": 1.0}}
    lost = campaign(MISSION, seeds=range(2), faults=unplug, worlds=[WORLD], device="mock",
                    folder=tmp_path / "lost")  # fmt: skip
    with pytest.raises(AssertionError, match=r"success rate >= 99\.0%, got 0\.0%") as e:
        lost.assert_success_rate(at_least=0.99)
    message = str(e.value)
    assert "device_disconnected 2" in message
    assert "arborist run missions/sort.yaml --device mock --seed 0" in message
    assert f"--faults {tmp_path / 'lost' / 'faults.yaml'}" in message


def test_the_docs_campaign_test_runs_as_written(tmp_path) -> None:
    """docs/campaigns.md's test, loaded as a module and run on 3 seeds in this process (the
    guide's 500 seeds on a cluster are what bench/bench_campaign.py and the guide measured)."""
    import importlib.util

    guide = (ROOT / "docs" / "campaigns.md").read_text()
    block = guide.split("on 3 seeds -->\n```python\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "test_from_guide.py"
    path.write_text(block)
    spec = importlib.util.spec_from_file_location("test_from_guide", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert len(module.SEEDS) == 500
    module.SEEDS, module.WORKERS = range(3), 0
    module.test_the_sort_tree_survives_slips(tmp_path / "rows")
