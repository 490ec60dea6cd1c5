"""Load-cell fitting (arborist.drivers.load_cells.fit_joints): a good cell is scaled, a dead one
is "does not feel the load" whatever sign rounding gives its slope, a reversed one says so."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from arborist.drivers.load_cells import LoadCellCalibrationError, Reading, fit_joints
from arborist.kinematics import Arm

ARM = Arm.default()
POSE_RAD = np.array([0.0, 0.6, -0.4])
MASSES_KG = (0.0, 0.25, 0.5)
SCALE = np.array([j.load_cell.scale_nm_per_count for j in ARM.robot.joints])
OFFSET_COUNTS = np.array([j.load_cell.offset_counts for j in ARM.robot.joints])


def readings(counts_of_torque, noise_counts: float = 0.5) -> list[Reading]:
    """One Reading per mass at POSE_RAD with counts = counts_of_torque(τ) (τ in N·m)."""
    out = []
    for mass in MASSES_KG:
        tau = ARM.gravity_torques(POSE_RAD, mass).reshape(3)
        out.append(
            Reading(mass, POSE_RAD, counts_of_torque(tau), np.full(3, noise_counts), replies=20)
        )
    return out


def test_a_cell_that_follows_the_load_is_scaled_to_its_true_scale():
    fits = fit_joints(ARM, readings(lambda tau: OFFSET_COUNTS + tau / SCALE), 10, SCALE)
    for j in (1, 2):  # the base axis is vertical: the masses do not load it
        assert fits[j].scaled
        assert fits[j].scale_nm_per_count == pytest.approx(SCALE[j], rel=1e-9)
    assert not fits[0].scaled


@settings(max_examples=50, deadline=None)
@given(wobble=st.lists(st.floats(-1e-6, 1e-6), min_size=3, max_size=3))
def test_a_dead_cell_does_not_feel_the_load_whatever_the_rounding(wobble):
    """A cell that reads the same with and without the mass: tiny wobbles of either sign (which
    is all rounding gives a zero slope) are "does not feel the load", never "reversed"."""
    wobbles = iter(wobble)

    def dead_shoulder(tau):
        counts = OFFSET_COUNTS + tau / SCALE
        counts[1] = OFFSET_COUNTS[1] + next(wobbles)
        return counts

    with pytest.raises(LoadCellCalibrationError, match=r"shoulder.*does not feel the load"):
        fit_joints(ARM, readings(dead_shoulder), 10, SCALE)


def test_a_cell_wired_reversed_is_named_as_reversed():
    def reversed_elbow(tau):
        counts = OFFSET_COUNTS + tau / SCALE
        counts[2] = OFFSET_COUNTS[2] - tau[2] / SCALE[2]
        return counts

    with pytest.raises(LoadCellCalibrationError, match=r"elbow.*fell as the load rose.*reversed"):
        fit_joints(ARM, readings(reversed_elbow), 10, SCALE)
