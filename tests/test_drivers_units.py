"""Unit conversions at the driver edge: ticks <-> rad, load-cell counts <-> N·m."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from arborist.robot import RobotDescription
from arborist.units import JointUnits

ROBOT = RobotDescription.default()
UNITS = JointUnits.from_robot(ROBOT)
finite = st.floats(-1e6, 1e6, allow_nan=False)


def test_a_full_turn_is_the_encoder_resolution():
    assert UNITS.rad_to_ticks(np.array([2 * math.pi]))[0] == ROBOT.encoder_ticks_per_rev


def test_load_cell_offset_reads_zero_and_scale_is_per_joint():
    offsets = [j.load_cell.offset_counts for j in ROBOT.joints]
    np.testing.assert_allclose(UNITS.counts_to_nm(offsets), 0.0)
    one_count_more = UNITS.counts_to_nm(np.array(offsets) + 1)
    np.testing.assert_allclose(
        one_count_more, [j.load_cell.scale_nm_per_count for j in ROBOT.joints]
    )


@given(st.lists(finite, min_size=3, max_size=3))
def test_round_trips(values):
    x = np.array(values)
    np.testing.assert_allclose(UNITS.ticks_to_rad(UNITS.rad_to_ticks(x)), x, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(UNITS.nm_to_counts(UNITS.counts_to_nm(x)), x, rtol=1e-12, atol=1e-6)
