"""Ticks at the declared rate: deadlines, late ticks and the achieved rate in the report."""

from __future__ import annotations

from pathlib import Path

import pytest

from arborist.mission import run_mission
from arborist.mission.pacing import TickPacer


def test_a_ticks_duration_comes_off_the_sleep():
    pacer = TickPacer(0.02, start_s=10.0)
    pacer.tick_started(10.0)
    assert pacer.tick_ended(10.005) == pytest.approx(0.015)  # 5 ms of work: 15 ms left
    pacer.tick_started(10.02)
    assert pacer.tick_ended(10.02) == pytest.approx(0.02)
    assert pacer.late == 0


def test_a_late_tick_is_counted_and_the_schedule_catches_up_or_reanchors():
    pacer = TickPacer(0.02, start_s=0.0)
    pacer.tick_started(0.0)
    assert pacer.tick_ended(0.025) == 0.0  # 5 ms past the next deadline: go on at once
    pacer.tick_started(0.025)
    assert pacer.tick_ended(0.03) == pytest.approx(0.01)  # back on the 20 ms grid
    pacer.tick_started(0.04)
    assert pacer.tick_ended(0.2) == 0.0  # far behind: start again from now
    pacer.tick_started(0.2)
    assert pacer.tick_ended(0.2) == pytest.approx(0.02)
    summary = pacer.summary()
    assert summary["late_ticks"] == 2
    assert summary["worst_overrun_s"] == pytest.approx(0.14)
    assert summary["achieved_hz"] == pytest.approx(3 / 0.2)


def mission(tmp_path: Path, rate_hz: float, seconds: float) -> Path:
    path = tmp_path / "wait.yaml"
    path.write_text(
        f"name: wait\ndevice: sim\nrate_hz: {rate_hz}\ntree:\n  wait: {{seconds: {seconds}}}\n"
    )
    return path


def test_on_the_lockstep_sim_the_rate_is_exact(tmp_path):
    result = run_mission(mission(tmp_path, 50, 1.0), report_path=tmp_path / "r.json")
    timing = result.report.to_dict()["timing"]
    assert result.outcome == "success"
    assert timing["achieved_hz"] == pytest.approx(50.0, rel=1e-6)
    assert timing["late_ticks"] == 0 and timing["rate_hz"] == 50.0


def test_on_the_realtime_sim_the_achieved_rate_is_within_two_percent(tmp_path):
    """connect("sim", realtime=True): robot time is the wall clock, and ticks take time."""
    from arborist.drivers import connect

    with connect("sim", realtime=True) as robot:
        result = run_mission(
            mission(tmp_path, 50, 3.0), robot=robot, report_path=tmp_path / "r.json"
        )
    timing = result.report.to_dict()["timing"]
    assert result.outcome == "success", result.reason
    assert timing["achieved_hz"] == pytest.approx(50.0, rel=0.02), timing
    assert timing["ticks"] >= 145
