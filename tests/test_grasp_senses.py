"""Grasps judged by what the arm can sense (no jaw sensor): the weighed mass confirms a grasp,
the torques going back to tare reveal a drop during transfer, and the held mass goes to the
firmware's payload. The sort mission's fault worlds are in tests/test_sort_mission.py."""

from __future__ import annotations

from pathlib import Path

import pytest

from arborist.testing import MissionHarness
from arborist.world.cell import Fault

ROOT = Path(__file__).resolve().parents[1]
SORT = ROOT / "missions" / "sort.yaml"


@pytest.fixture(scope="module")
def dropped_in_transfer(tmp_path_factory):
    """The default world; the first object falls out of the gripper on its way to the bin."""
    report = tmp_path_factory.mktemp("runs") / "report.json"
    with MissionHarness(SORT, device="sim", seed=1, report_path=report) as h:

        def drop_soon(h: MissionHarness) -> None:
            cell = h.resource("cell")
            held = cell.held.name
            cell.faults.append(Fault(held, "slip", "at_time", at_s=h.time_s + 0.3))
            h.dropped = held

        h.after("weigh", "SUCCESS", drop_soon)
        h.run_until_done()
    return h


def test_a_drop_during_transfer_is_seen_by_the_load_cells(dropped_in_transfer):
    h = dropped_in_transfer
    records = {o["truth"]["object"]: o for o in h.report.to_dict()["objects"] if "truth" in o}
    entry = records[h.dropped]
    (failure,) = entry["failures"]
    assert failure["node"] == "place" and failure["code"] == "dropped"
    assert failure["reason"].startswith("object dropped: nothing held on arrival")
    assert "the load cells weigh" in failure["reason"]
    assert entry["done"]["placed"] is False
    others = [o for name, o in records.items() if name != h.dropped]
    assert all(o["done"]["placed"] for o in others)


def test_the_held_mass_goes_to_the_firmware_and_back_to_zero(dropped_in_transfer):
    payloads = [c.args["mass_kg"] for c in dropped_in_transfer.commands("set_payload")]
    assert any(0.02 < m < 0.25 for m in payloads)  # weighed objects of 35..200 g
    assert payloads[-1] == 0.0  # released (or dropped): nothing held at the end


def test_with_a_declared_jaw_sensor_grasps_are_judged_by_the_jaw(tmp_path):
    """A team that adds an opening sensor declares it; the mock then reports the jaw."""
    from arborist.drivers.description_file import user_copy, write_fields

    arm = user_copy(tmp_path / "arm.yaml")
    write_fields(arm, {("gripper", "feedback"): "opening_sensor"})
    missions = ROOT / "missions"
    text = SORT.read_text().replace("world: worlds/", f"world: {missions}/worlds/")
    text = text.replace("cameras/", f"{missions}/cameras/")
    mission = tmp_path / "sort.yaml"
    mission.write_text(f"robot: {arm}\n" + text)
    with MissionHarness(mission, device="mock", report_path=tmp_path / "r.json") as h:
        h.run_until_done()
    h.assert_outcome("success")
    objects = h.report.to_dict()["objects"]
    assert len(objects) == 6 and all(o["done"]["placed"] for o in objects)
    # The jaw, not a weighing, confirms each grasp: only weigh and place set the payload.
    assert len(h.commands("set_payload")) == 2 * len(objects)
