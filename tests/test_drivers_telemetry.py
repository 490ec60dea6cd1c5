"""Telemetry: CSV recording of every exchange and loading it back."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arborist.drivers import connect, load_telemetry
from arborist.drivers.telemetry import COLUMNS, TelemetryError, TelemetryRecorder


def test_round_trip_through_csv(tmp_path):
    path = tmp_path / "run.csv"
    with connect("mock", telemetry=path) as robot:
        robot.move_joints([0.2, 0.6, 0.1])
        robot.sleep(0.5)
    data = load_telemetry(path)
    assert len(data) == 100  # 0.5 s at one sample per 5 ms
    assert np.all(np.diff(data.time_s) > 0)
    np.testing.assert_allclose(data.setpoint_rad[-1], [0.2, 0.6, 0.1])
    np.testing.assert_allclose(data.q_rad[-1], [0.2, 0.6, 0.1])
    assert data.qd_rad_s.shape == data.torque_nm.shape == (100, 3)
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    assert "q0_rad" in COLUMNS and "tau2_nm" in COLUMNS and "qd1_rad_s" in COLUMNS


def test_in_memory_recorder_matches_the_file(tmp_path):
    memory = TelemetryRecorder()
    with connect("mock", telemetry=memory, seed=1) as robot:
        robot.sleep(0.05)
    path = tmp_path / "b.csv"
    with connect("mock", telemetry=path, seed=1) as robot:
        robot.sleep(0.05)
    np.testing.assert_array_equal(memory.telemetry().torque_nm, load_telemetry(path).torque_nm)
    assert np.isnan(memory.telemetry().setpoint_rad).all()  # no setpoint sent yet


def _replace_cell(line: str, index: int, value: str) -> str:
    cells = line.split(",")
    cells[index] = value
    return ",".join(cells)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda lines: ["time,q", *lines[1:]], r":1: not an arborist telemetry header"),
        (lambda lines: [*lines[:2], "1,2,3"], rf":3: expected {len(COLUMNS)} columns, got 3"),
        (
            lambda lines: [*lines[:2], _replace_cell(lines[1], 4, "x")],
            r":3: column q0_rad: not a number",
        ),
        (
            lambda lines: [*lines[:2], _replace_cell(lines[1], 0, "inf")],
            r":3: column time_s: not finite",
        ),
    ],
)
def test_bad_files_name_line_and_column(tmp_path, edit, message):
    path = tmp_path / "run.csv"
    with connect("mock", telemetry=path) as robot:
        robot.sleep(0.01)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(TelemetryError, match=message):
        load_telemetry(path)


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=50)
@given(st.text(max_size=300))
def test_fuzz_load_gives_telemetry_or_a_clean_error(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(",".join(COLUMNS) + "\n" + text, encoding="utf-8")
    try:
        data = load_telemetry(path)
    except TelemetryError:
        return
    assert data.q_rad.shape == (len(data), 3)
