"""Campaign inputs and figures: seed ranges, --set sweeps, fault mixes (errors with
file:line:col, the draw per seed), case keys, the Wilson interval, reason codes, the summary."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.campaign import CampaignError, CampaignSpec, Summary, load_fault_mix
from arborist.campaign.cases import MAX_CASES, grid_row, parse_seeds
from arborist.campaign.faultmix import mix_text, parse_fault_mix
from arborist.campaign.judge import reason_code
from arborist.campaign.overrides import parse_set
from arborist.campaign.stats import wilson_interval
from arborist.yamlsource import parse_yaml

ROOT = Path(__file__).resolve().parents[1]
MISSION = str(ROOT / "missions/sort.yaml")
WORLD = str(ROOT / "tests/data/campaign_world.yaml")


def mix(text: str):
    data, locations = parse_yaml(text, "mix.yaml")
    return parse_fault_mix(data, locations)


# ---------------------------------------------------------------- options
def test_seed_ranges() -> None:
    assert parse_seeds("0:5") == [0, 1, 2, 3, 4]
    assert parse_seeds("7") == [7]
    assert parse_seeds("1,5,9") == [1, 5, 9]
    for bad, words in [("5:5", "holds no seed"), ("a:b", "whole numbers"), ("-1:2", ">= 0"),
                       ("1,1", "twice")]:  # fmt: skip
        with pytest.raises(CampaignError, match=words):
            parse_seeds(bad)


def test_a_campaign_too_large_to_hold_is_refused_before_anything_is_built() -> None:
    with pytest.raises(CampaignError, match=r"--seeds 0:100000000000: 100000000000 seeds; a "):
        parse_seeds("0:100000000000")  # was a MemoryError
    assert len(parse_seeds(f"0:{MAX_CASES}")) == MAX_CASES
    ten = [0.01 * i for i in range(1, 11)]
    grid = {f"grasp.p{i}": ten for i in range(7)}  # 10**7 settings: never built
    with pytest.raises(CampaignError, match=r"= 20000000 cases; a campaign runs at most"):
        CampaignSpec.build(MISSION, seeds="0:2", worlds=[WORLD], sweeps=grid)


@given(st.lists(st.lists(st.integers(), min_size=1, max_size=4), min_size=1, max_size=4))
def test_a_sampled_setting_is_the_row_of_the_grid_it_names(columns) -> None:
    grid = list(itertools.product(*columns))
    assert [tuple(grid_row(columns, i)) for i in range(len(grid))] == grid


def test_set_sweeps_read_yaml_values() -> None:
    assert parse_set("grasp.min_opening=0.05,0.1") == ("grasp.min_opening", [0.05, 0.1])
    assert parse_set("Pick up.flag=true,false") == ("Pick up.flag", [True, False])
    assert parse_set("detect.colours=[red, blue],[green]") == (
        "detect.colours",
        [["red", "blue"], ["green"]],
    )
    for bad, words in [
        ("grasp=1", "node.param=value"),
        ("grasp.x=", "empty value"),
        ("grasp.x=1,1", "twice"),
        ("grasp.x={a: 1}", "expected a number"),
    ]:
        with pytest.raises(CampaignError, match=words):
            parse_set(bad)


def test_a_sweep_value_is_checked_against_the_parameter_before_any_run() -> None:
    with pytest.raises(CampaignError, match=r"must be <= 1.0, got 2.0 \(node 'grasp'\)"):
        CampaignSpec.build(MISSION, sweeps={"grasp.min_opening": [0.1, 2]})
    with pytest.raises(CampaignError, match="did you mean 'min_opening'"):
        CampaignSpec.build(MISSION, sweeps={"grasp.min_openin": [0.1]})
    with pytest.raises(CampaignError, match=r"no node named or typed 'grsp'.*'grasp'"):
        CampaignSpec.build(MISSION, sweeps={"grsp.min_opening": [0.1]})


def test_a_sweep_is_a_grid_or_a_seeded_sample_of_it() -> None:
    sweeps = {"grasp.min_opening": [0.05, 0.1, 0.15], "place.above_m": [0.01, 0.02]}
    spec = CampaignSpec.build(MISSION, seeds="0:2", worlds=[WORLD], sweeps=sweeps)
    assert len(spec.settings()) == 6 and len(spec.cases()) == 12
    sampled = CampaignSpec.build(MISSION, seeds="0:2", worlds=[WORLD], sweeps=sweeps, sample=4)
    assert len(sampled.settings()) == 4 and set(map(str, sampled.settings())) <= set(
        map(str, spec.settings())
    )
    again = CampaignSpec.build(MISSION, seeds="0:2", worlds=[WORLD], sweeps=sweeps, sample=4)
    assert again.settings() == sampled.settings()
    with pytest.raises(CampaignError, match=r"--sample 7: expected 1..6"):
        CampaignSpec.build(MISSION, worlds=[WORLD], sweeps=sweeps, sample=7)


def test_the_override_reaches_the_built_node() -> None:
    from arborist.campaign.execute import load_mission_for

    mission = load_mission_for(MISSION, WORLD, {"grasp.min_opening": 0.2})
    grasps = [s for r in mission.subtrees.values() for s in r.walk() if s.type == "grasp"]
    assert grasps and all(s.params["min_opening"] == 0.2 for s in grasps)
    plain = load_mission_for(MISSION, WORLD, {})
    assert plain is not mission and all(
        s.params.get("min_opening", 0.1) == 0.1
        for r in plain.subtrees.values()
        for s in r.walk()
        if s.type == "grasp"
    )


# ---------------------------------------------------------------- fault mixes
@pytest.mark.parametrize(
    ("text", "where", "words"),
    [
        ("faults:\n  - {kind: slp, probability: 0.1}\n", "2:12", "expected one of slip"),
        ("faults:\n  - {kind: slip, probability: 1.5}\n", "2:31", "within 0..1"),
        ("faults:\n  - {kind: slip, probability: 0.1, hieght_m: 1}\n", "2:46", "unknown field"),
        ("faults:\n  - {kind: nudge, probability: 0.1}\n", "2:5", "missing field 'offset_m'"),
        ("faults:\n  - {kind: lose_device, probability: 0.1, at_s: [5, 1]}\n", "2:49", "lo <= hi"),
        ("faults:\n  - {kind: lose_device, probability: 0.1, objects: [a]}\n", "2:52", "per case"),
        ("faults:\n  - {kind: stuck_joint, probability: 0.1, joint: 3}\n", "2:50", "joint 0..2"),
        ("faults: {kind: slip}\n", "1:9", "expected a list"),
        ("fault: []\n", "1:8", "unknown field"),
    ],
)
def test_a_bad_fault_mix_names_file_line_and_column(text: str, where: str, words: str) -> None:
    with pytest.raises(CampaignError, match=words) as error:
        mix(text)
    assert str(error.value).startswith(f"mix.yaml:{where}: "), str(error.value)


def test_a_fault_mix_file_is_read_and_checked_against_the_world_and_device(tmp_path) -> None:
    path = tmp_path / "mix.yaml"
    path.write_text("faults:\n  - {kind: slip, probability: 0.1, objects: [nobody]}\n")
    with pytest.raises(CampaignError, match=r"mix.yaml:2:5: objects: world .* no object 'nobody'"):
        CampaignSpec.build(MISSION, worlds=[WORLD], faults=path)
    path.write_text("faults:\n  - {kind: stuck_joint, probability: 0.1, joint: 1}\n")
    with pytest.raises(CampaignError, match=r"needs the mock device; .* runs on 'sim'"):
        CampaignSpec.build(MISSION, worlds=[WORLD], faults=path)
    path.write_text("faults: [\n")
    with pytest.raises(CampaignError, match=r"mix\.yaml:"):
        load_fault_mix(path)
    with pytest.raises(CampaignError, match="cannot read"):
        load_fault_mix(tmp_path / "absent.yaml")


def test_the_draw_follows_the_probabilities_and_the_seed() -> None:
    faults = mix(
        "faults:\n  - {kind: slip, probability: 0.2}\n"
        "  - {kind: lose_device, probability: 0.05, at_s: [2, 25]}\n"
    )
    names = ["a", "b", "c"]
    draws = [faults.draw(seed, names) for seed in range(2000)]
    assert draws == [faults.draw(seed, names) for seed in range(2000)]  # the seed decides
    slips = sum(1 for d in draws for f in d if f["kind"] == "slip")
    lost = [f for d in draws for f in d if f["kind"] == "lose_device"]
    low, high = wilson_interval(slips, 3 * 2000)
    assert low <= 0.2 <= high
    low, high = wilson_interval(len(lost), 2000)
    assert low <= 0.05 <= high
    assert all(2 <= f["at_s"] <= 25 for f in lost) and len({f["at_s"] for f in lost}) > 10
    objects = [f["object"] for d in draws for f in d if f["kind"] == "slip"]
    assert set(objects) == set(names)


def test_a_mapping_becomes_a_checked_mix() -> None:
    data, locations = parse_yaml(mix_text({"slip": 0.05, "nudge": {"probability": 0.1,
                                 "offset_m": [0.03, 0]}}), "kit")  # fmt: skip
    rules = parse_fault_mix(data, locations).rules
    assert [(r.kind, r.probability) for r in rules] == [("slip", 0.05), ("nudge", 0.1)]
    assert rules[1].fields["offset_m"] == (0.03, 0.0)


def test_case_keys_change_with_what_decides_the_outcome(tmp_path) -> None:
    spec = CampaignSpec.build(MISSION, seeds="0:3", worlds=[WORLD])
    keys = [c.key for c in spec.cases()]
    assert len(set(keys)) == 3 and keys == [c.key for c in spec.cases()]
    swept = CampaignSpec.build(MISSION, seeds="0:3", worlds=[WORLD],
                               sweeps={"grasp.min_opening": [0.1]})  # fmt: skip
    assert not set(keys) & {c.key for c in swept.cases()}
    world = tmp_path / "world.yaml"
    world.write_text(Path(WORLD).read_text() + "# another file\n")
    other = CampaignSpec.build(MISSION, seeds="0:3", worlds=[str(world)])
    assert not set(keys) & {c.key for c in other.cases()}


# ---------------------------------------------------------------- figures
def test_wilson_interval_known_values() -> None:
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(99, 100) == pytest.approx((0.9455, 0.9982), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError):
        wilson_interval(3, 2)


@given(st.integers(1, 5000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_the_interval_holds_the_rate_and_matches_scipy(case: tuple[int, int]) -> None:
    from scipy.stats import binomtest

    k, n = case
    low, high = wilson_interval(k, n)
    assert 0.0 <= low <= k / n <= high <= 1.0
    reference = binomtest(k, n).proportion_ci(0.95, method="wilson")
    assert (low, high) == pytest.approx((reference.low, reference.high), abs=1e-9)


def test_reason_codes_come_from_the_failure_or_its_node() -> None:
    assert reason_code({"code": "grasp_missed", "node": "grasp"}) == "grasp_missed"
    assert reason_code({"reason": "grasp missed", "node": "grasp"}) == "grasp_failed"
    assert reason_code({"node": "Pick Up"}) == "pick_up_failed"
    assert reason_code({}) == "unknown_failed"


def _case(index, *, success, outcome="success", codes=(), params=None, kinds=(), node=None):
    return {
        "key": f"k{index}", "index": index, "seed": index, "world": "w.yaml",
        "faults": "[]", "params": json.dumps(params or {}), "fault_kinds": list(kinds),
        "outcome": outcome, "reason": "", "success": success, "case_code": None,
        "case_node": node, "codes": list(codes), "duration_s": 10.0 + index, "ticks": 100,
        "objects": 1, "objects_correct": int(success), "objects_wrong": int(not success),
        "command": f"arborist run m.yaml --seed {index}",
    }  # fmt: skip


def test_the_summary_counts_rates_reasons_and_ranks_the_worst(tmp_path) -> None:
    cases = [
        _case(0, success=True, params={"g.x": 1}),
        _case(1, success=False, codes=["grasp_failed"], params={"g.x": 1}, kinds=["slip"]),
        _case(2, success=False, outcome="error", codes=["device_disconnected"],
              params={"g.x": 2}, kinds=["lose_device"]),
        _case(3, success=True, params={"g.x": 2}),
    ]  # fmt: skip
    objects = [
        {"key": "k1", "nodes": ["grasp"], "cycle_s": 4.0, "mass_error_g": 1.5,
         "placement_error_m": None, "correct": False},
        {"key": "k0", "nodes": [], "cycle_s": 5.0, "mass_error_g": -0.5,
         "placement_error_m": 0.001, "correct": True},
    ]  # fmt: skip
    summary = Summary.of(cases, objects, sweeps=["g.x"])
    assert (summary.success.successes, summary.success.trials) == (2, 4)
    assert {v: (r.successes, r.trials) for v, r in summary.by_sweep["g.x"].items()} == {
        "1": (1, 2),
        "2": (1, 2),
    }
    assert summary.reasons == {"grasp_failed": 1, "device_disconnected": 1}
    assert summary.reasons_by_node == {"grasp": 1}
    assert summary.by_fault["lose_device"].trials == 1
    assert [w["index"] for w in summary.worst[:2]] == [2, 1]  # the error first
    assert summary.cycle_s.percentile(50) == 4.5
    text = "\n".join(summary.lines())
    assert "50.0% (2/4, 95 % CI 15.0%-85.0%)" in text
    assert "arborist run m.yaml --seed 2" in text
    page = summary.write(tmp_path)
    body = page.read_text()
    assert "## Worst cases" in body and "`arborist run m.yaml --seed 2`" in body
    for png in ("cycle_time.png", "mass_error.png", "success_by_g_x.png"):
        assert f"]({png})" in body
        assert (tmp_path / png).read_bytes()[:4] == b"\x89PNG"


def test_a_case_whose_mission_differs_where_it_runs_stops_the_campaign(tmp_path) -> None:
    from arborist.campaign import run_campaign
    from arborist.campaign.errors import CaseFailedError

    spec = CampaignSpec.build(MISSION, seeds="0:2", worlds=[WORLD])
    spec.mission_digest = "0" * 64  # as if the client had another copy of the mission
    with pytest.raises(CaseFailedError, match="copy of the mission differs"):
        run_campaign(spec, tmp_path, workers=0)


_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True),
    st.text(max_size=5), st.lists(st.floats(-1, 1), max_size=3),
    st.sampled_from(["slip", "nudge", "remove", "push", "lose_device", "stuck_joint"]),
)  # fmt: skip
_KEYS = st.sampled_from(["kind", "probability", "objects", "offset_m", "to_m", "at_s",
                         "height_m", "within_m", "joint", "duration_s", "other"])  # fmt: skip


@given(st.one_of(
    st.lists(st.dictionaries(_KEYS, _VALUES, max_size=6), max_size=4),
    _VALUES,
    st.text(max_size=40),
))  # fmt: skip
def test_any_fault_mix_is_read_or_refused_with_a_campaign_error(faults) -> None:
    import tempfile

    import yaml

    text = faults if isinstance(faults, str) else yaml.safe_dump({"faults": faults})
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "mix.yaml"
        path.write_text(text, encoding="utf-8")
        try:
            loaded = load_fault_mix(path)
        except CampaignError as error:
            assert str(error).startswith(str(path)), str(error)
            return
    for rule in loaded.rules:
        assert 0 <= rule.probability <= 1
    loaded.draw(0, ["a", "b"])
