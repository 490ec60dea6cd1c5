"""Weighing from joint torques: F = Jp^-T tau after a tare at the same pose (seed 2.2.8)."""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from arborist.kinematics import Arm
from arborist.weighing import WeighingError, check_classes, classify, estimate_mass, tool_force

ARM = Arm.default()
CLASSES = {"light": (0.0, 100.0), "heavy": (100.0, 1000.0)}

poses = st.tuples(
    st.floats(-1.2, 1.2),  # base, rad
    st.floats(0.1, 1.4),  # shoulder, rad
    st.floats(-0.9, 0.9),  # elbow, rad (away from the stretched-out singularity)
).map(np.array)


@given(q=poses, mass_g=st.floats(5.0, 500.0))
def test_payload_torque_gives_back_its_mass(q, mass_g):
    assume(abs(mass_g - 100.0) > 1e-6)  # right at the class boundary round-off decides
    tare = ARM.gravity_torques(q)
    loaded = ARM.gravity_torques(q, payload_kg=mass_g / 1000.0)
    weight = estimate_mass(ARM, q, loaded, tare, classes=CLASSES)
    assert weight.mass_g == pytest.approx(mass_g, rel=1e-6)
    assert weight.residual_nm < 1e-9
    assert weight.weight_class == ("light" if mass_g < 100 else "heavy")


def test_tare_removes_the_arms_own_gravity():
    q = np.array([0.3, 0.8, -0.2])
    own = ARM.gravity_torques(q)
    assert estimate_mass(ARM, q, own, own).mass_g == pytest.approx(0.0, abs=1e-9)


def test_noisy_torques_still_classify():
    rng = np.random.default_rng(7)
    q = np.array([0.0, 0.9, -0.4])
    tare = ARM.gravity_torques(q)
    for mass_g, expected in [(40.0, "light"), (200.0, "heavy")]:
        loaded = ARM.gravity_torques(q, payload_kg=mass_g / 1000)
        noisy = loaded + rng.normal(0.0, 0.002, 3)  # N·m, after load-cell averaging
        assert estimate_mass(ARM, q, noisy, tare, classes=CLASSES).weight_class == expected


def test_singular_pose_is_refused():
    # Tool on the base axis: the base joint cannot sense any force, Jp loses rank.
    l2, l3 = ARM.robot.joints[1].a_m, ARM.robot.joints[2].a_m
    shoulder = np.radians(100.0)
    elbow = np.arccos(-l2 * np.cos(shoulder) / l3) - shoulder + np.pi / 2
    q = np.array([0.0, shoulder, elbow])
    assert np.hypot(*ARM.fk(q)[:2]) < 1e-12
    with pytest.raises(WeighingError, match="singularity"):
        tool_force(ARM, q, np.zeros(3))


def test_bad_inputs_name_the_problem():
    with pytest.raises(WeighingError, match="non-finite"):
        tool_force(ARM, np.array([0.0, np.nan, 0.0]), np.zeros(3))
    with pytest.raises(WeighingError, match="3 joint angles"):
        tool_force(ARM, np.zeros(2), np.zeros(3))


def test_class_table_checks():
    assert classify(99.9, CLASSES) == "light"
    assert classify(100.0, CLASSES) == "heavy"
    assert classify(2000.0, CLASSES) is None
    check_classes(CLASSES)
    with pytest.raises(WeighingError, match="overlap"):
        check_classes({"a": (0, 100), "b": (50, 200)})
    with pytest.raises(WeighingError, match="low < high"):
        check_classes({"a": (100, 0)})
