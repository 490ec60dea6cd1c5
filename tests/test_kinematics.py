"""Arm kinematics: FK against an independent DH product, IK round trips, Jacobians, statics."""

from __future__ import annotations

import math

import msgspec
import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from arborist.kinematics import Arm, KinematicStructureError, UnreachableError
from arborist.robot import RobotDescription, builtin_robot_path

ARM = Arm.default()
L1, L2, L3 = 0.135, 0.175, 0.16928


def _dh(theta, d, a, alpha):
    ct, st_, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st_ * ca, st_ * sa, a * ct],
            [st_, ct * ca, -ct * sa, a * st_],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _frames(arm: Arm, q) -> list[np.ndarray]:
    """T_0^1, T_0^2, T_0^3 by multiplying full DH matrices: an independent reference."""
    T = np.eye(4)
    out = []
    for joint, qi in zip(arm.robot.joints, q, strict=True):
        T = T @ _dh(qi + joint.theta_offset_rad, joint.d_m, joint.a_m, joint.alpha_rad)
        out.append(T)
    return out


joint_angles = st.tuples(
    *(st.floats(float(lo), float(up)) for lo, up in zip(ARM.lower_rad, ARM.upper_rad, strict=True))
).map(np.array)


def _elbow_of(q) -> str:
    """Which elbow label the closed form should give for configuration q (world-frame above)."""
    b2 = q[1] + ARM._off2
    u = L2 * math.cos(b2) + L3 * math.cos(b2 + q[2] + ARM._off3)
    gamma_sin = math.sin(q[2] + ARM._off3)
    return "up" if gamma_sin * (1.0 if u >= 0 else -1.0) < 0 else "down"


# -- forward kinematics ---------------------------------------------------------------------------


def test_home_pose_is_l2_0_l1_minus_l3():
    np.testing.assert_allclose(ARM.fk([0.0, 0.0, 0.0]), [L2, 0.0, L1 - L3], atol=1e-15)
    np.testing.assert_allclose(
        ARM.fk(np.zeros((2, 5, 3))), np.broadcast_to([L2, 0, L1 - L3], (2, 5, 3)), atol=1e-15
    )


def test_link_lengths_come_from_the_description(tmp_path):
    text = builtin_robot_path().read_text().replace("a_m: 0.175", "a_m: 0.2")
    path = tmp_path / "long.yaml"
    path.write_text(text)
    arm = Arm.from_yaml(path)
    assert arm.robot.joints[1].a_m == 0.2
    np.testing.assert_allclose(arm.fk([0, 0, 0]), [0.2, 0, L1 - L3], atol=1e-15)
    assert arm.reach_m == pytest.approx(0.2 + L3)


@given(joint_angles)
def test_fk_matches_dh_product_and_joint_positions(q):
    frames = _frames(ARM, q)
    np.testing.assert_allclose(ARM.fk(q), frames[2][:3, 3], atol=1e-14)
    pts = ARM.joint_positions(q)
    assert pts.shape == (4, 3)
    np.testing.assert_allclose(pts[0], 0.0)
    for k in range(3):
        np.testing.assert_allclose(pts[k + 1], frames[k][:3, 3], atol=1e-14)


@given(arrays(float, (7, 3), elements=st.floats(-3.0, 3.0)))
def test_batch_paths_equal_scalar_paths(q):
    fk_batch, jac_batch = ARM.fk(q), ARM.jacobian(q)
    for i in range(len(q)):
        np.testing.assert_allclose(ARM.fk(q[i]), fk_batch[i], rtol=0, atol=1e-15)
        np.testing.assert_allclose(ARM.jacobian(q[i]), jac_batch[i], rtol=0, atol=1e-15)


def test_shapes_of_nested_batches():
    q = np.zeros((2, 4, 3))
    assert ARM.fk(q).shape == (2, 4, 3)
    assert ARM.joint_positions(q).shape == (2, 4, 4, 3)
    assert ARM.jacobian(q).shape == (2, 4, 6, 3)
    assert ARM.tool_velocity(q, q).shape == (2, 4, 6)
    assert ARM.ik(ARM.fk(q + ARM.home_rad)).shape == (2, 4, 3)


@pytest.mark.parametrize("bad", [[0.0, 0.0], [[1.0]], [0.0, math.nan, 0.0]])
def test_bad_joint_input_is_a_clear_error(bad):
    with pytest.raises(ValueError, match="q must"):
        ARM.fk(bad)


# -- closed-form inverse kinematics ---------------------------------------------------------------


@given(joint_angles)
def test_fk_ik_round_trip_for_the_configurations_own_elbow(q):
    p = ARM.fk(q)
    if math.hypot(p[0], p[1]) < 1e-9 or abs(math.sin(q[2] + ARM._off3)) < 1e-9:
        return  # base axis / straight arm: the elbow label is ambiguous, covered below
    q_ik = ARM.ik(p, _elbow_of(q))
    np.testing.assert_allclose(ARM.fk(q_ik), p, atol=1e-12)
    assert ARM.within_limits(q_ik)


@given(joint_angles, st.sampled_from(["up", "down"]))
def test_both_elbows_round_trip_where_they_exist(q, elbow):
    p = ARM.fk(q)
    q_ik, ok = ARM.ik(p, elbow, return_mask=True)
    if ok:
        np.testing.assert_allclose(ARM.fk(q_ik), p, atol=1e-12)
        assert ARM.within_limits(q_ik)
        np.testing.assert_allclose(ARM.ik(p, elbow), q_ik, atol=1e-12)
    else:
        assert np.isnan(q_ik).all()
        with pytest.raises(UnreachableError):
            ARM.ik(p, elbow)


def test_elbow_up_is_above_the_shoulder_target_line_and_down_below():
    p = ARM.fk([0.2, 0.5, 1.9])  # near full reach, where the elbow-down pose is within limits
    for elbow, above in (("up", True), ("down", False)):
        _, shoulder, elbow_pt, tool = ARM.joint_positions(ARM.ik(p, elbow))
        line_z = shoulder[2] + (tool[2] - shoulder[2]) * (
            np.hypot(*elbow_pt[:2]) / np.hypot(*tool[:2])
        )
        assert (elbow_pt[2] > line_z) == above
    np.testing.assert_allclose(ARM.ik(ARM.fk(ARM.home_rad), "up"), ARM.home_rad, atol=1e-12)


def test_reaching_behind_turns_the_base_and_goes_over_the_top():
    q = np.array([0.3, math.radians(120), math.radians(40)])
    p = ARM.fk(q)
    assert p[0] < 0  # behind the base: facing it would need the base at ~ -160 deg
    q_ik = ARM.ik(p, _elbow_of(q))
    np.testing.assert_allclose(q_ik, q, atol=1e-12)


def test_target_on_the_base_axis_chooses_base_zero():
    b2 = math.radians(100.0)  # a pose with the tool on the axis, within limits
    b3 = math.acos(-L2 * math.cos(b2) / L3)
    p = np.array([0.0, 0.0, ARM.fk([0.0, b2, b3 - b2 + math.pi / 2])[2]])
    for elbow in ("up", "down"):  # on the axis the two elbows are mirror images
        q = ARM.ik(p, elbow)
        assert q[0] == 0.0
        np.testing.assert_allclose(ARM.fk(q), p, atol=1e-12)
        np.testing.assert_allclose(ARM.ik(p[None], elbow)[0], q, atol=1e-12)


@given(arrays(float, (50, 3), elements=st.floats(-0.4, 0.5)), st.sampled_from(["up", "down"]))
@example(  # just past the base's +90 deg limit: clipped onto it
    np.vstack([[-1.97264005e-10, 0.25, -1.97264005e-10], np.full((49, 3), -1.97264005e-10)]), "up"
)
def test_batch_ik_agrees_with_single_and_never_returns_a_wrong_angle(p, elbow):
    q, ok = ARM.ik(p, elbow, return_mask=True)
    assert np.isnan(q[~ok]).all()
    # A target a hair beyond a joint limit (up to 1e-9 rad of round-off) is clipped onto the
    # limit, which moves the tool by at most reach x 1e-9 rad, well under a nanometre.
    np.testing.assert_allclose(ARM.fk(q[ok]), p[ok], atol=ARM.reach_m * 1e-9)
    assert ARM.within_limits(q[ok]).all()
    for i in range(len(p)):
        if ok[i]:
            np.testing.assert_allclose(ARM.ik(p[i], elbow), q[i], atol=1e-12)
        else:
            with pytest.raises(UnreachableError):
                ARM.ik(p[i], elbow)
    if not ok.all():
        with pytest.raises(UnreachableError) as info:
            ARM.ik(p, elbow)
        assert info.value.indices == [(int(i),) for i in np.flatnonzero(~ok)]
        np.testing.assert_array_equal(info.value.mask, ~ok)
        assert len(info.value.reasons) == (~ok).sum()


def test_out_of_reach_message_says_by_how_much():
    with pytest.raises(
        UnreachableError,
        match=r"0\.4\d+ m from the shoulder exceeds reach "
        r"0\.3443 m by 0\.0\d+ m",
    ):
        ARM.ik([0.41, 0.0, L1])
    with pytest.raises(UnreachableError, match=r"inside the minimum reach 0\.0057 m"):
        ARM.ik([0.001, 0.0, L1])
    assert issubclass(UnreachableError, ValueError)


def test_joint_limit_message_names_the_joint_limit_and_excess():
    # The elbow at -90 deg (+ offset) would need 10 deg below the shoulder's -15 deg limit.
    q = np.array([0.0, math.radians(-25.0), 0.0])
    with pytest.raises(
        UnreachableError,
        match=r"shoulder angle -25\.0 deg is below lower limit -15\.0 deg by 10\.0 deg",
    ):
        ARM.ik(ARM.fk(q), "up")
    q = np.array([0.0, math.radians(60.0), math.radians(140.0)])  # elbow past its 130 deg
    with pytest.raises(
        UnreachableError,
        match=r"elbow angle 140\.0 deg exceeds upper limit "
        r"130\.0 deg by 10\.0 deg",
    ):
        ARM.ik(ARM.fk(q), "down")


def test_batch_error_lists_the_failing_points():
    p = np.array([[0.5, 0.0, 0.2], ARM.fk(ARM.home_rad), [math.nan, 0.0, 0.0]])
    with pytest.raises(UnreachableError) as info:
        ARM.ik(p)
    err = info.value
    assert err.indices == [(0,), (2,)]
    assert "2 of 3 targets unreachable" in str(err)
    assert "not finite" in err.reasons[1]
    grid = np.broadcast_to(p, (2, 3, 3))
    with pytest.raises(UnreachableError) as info:
        ARM.ik(grid)
    assert info.value.indices == [(0, 0), (0, 2), (1, 0), (1, 2)]


def test_bad_elbow_name():
    with pytest.raises(ValueError, match="elbow must be"):
        ARM.ik(ARM.fk(ARM.home_rad), elbow="sideways")


# -- differential kinematics ----------------------------------------------------------------------


def _orientation_rate(q, qd, h=1e-6):
    R = lambda t: _frames(ARM, q + t * qd)[2][:3, :3]  # noqa: E731
    W = (R(h) - R(-h)) / (2 * h) @ R(0).T
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


@given(joint_angles, st.tuples(*[st.floats(-1, 1)] * 3).map(np.array))
def test_jacobian_matches_finite_differences(q, qd):
    J = ARM.jacobian(q)
    h = 1e-6
    fd = (ARM.fk(q + h * qd) - ARM.fk(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(J[:3] @ qd, fd, atol=1e-9)
    np.testing.assert_allclose(J[3:] @ qd, _orientation_rate(q, qd), atol=1e-8)
    np.testing.assert_allclose(ARM.tool_velocity(q, qd), J @ qd, atol=1e-15)


@given(joint_angles, st.tuples(*[st.floats(-2, 2)] * 3).map(np.array))
def test_jacobian_dot_matches_finite_differences(q, qd):
    h = 1e-6
    Jp = lambda t: ARM.jacobian(q + t * qd)[:3]  # noqa: E731
    fd = (Jp(h) - Jp(-h)) / (2 * h) @ qd
    np.testing.assert_allclose(ARM.jacobian_dot_qd(q, qd), fd, atol=1e-8)


@given(joint_angles, st.tuples(*[st.floats(-0.5, 0.5)] * 3).map(np.array))
def test_joint_velocity_inverts_tool_velocity_away_from_singularities(q, v):
    s_min = np.linalg.svd(ARM.jacobian(q)[:3], compute_uv=False)[-1]
    qd = ARM.joint_velocity(q, v)
    if s_min >= 0.01:
        np.testing.assert_allclose(ARM.tool_velocity(q, qd)[:3], v, atol=1e-12)
    # With the default damping the gain is at most 1 / threshold everywhere.
    assert np.linalg.norm(qd) <= np.linalg.norm(v) / 0.01 + 1e-9


def test_joint_velocity_is_damped_at_singularities():
    straight = np.array([0.0, 0.3, math.pi / 2])  # link 3 in line with link 2
    b2 = math.radians(60.0)  # choose link 3 so that the tool lies on the base axis
    b3 = -math.acos(-L2 * math.cos(b2) / L3)
    on_axis = np.array([0.0, b2, b3 - b2 + math.pi / 2])
    assert np.hypot(*ARM.fk(on_axis)[:2]) < 1e-12
    for q in (straight, on_axis):
        qd = ARM.joint_velocity(q, [0.1, 0.1, 0.1])
        assert np.isfinite(qd).all()
        assert np.linalg.norm(qd) < 10.0  # bounded; the exact inverse would be huge or infinite
    batch = ARM.joint_velocity(np.stack([straight, ARM.home_rad]), np.full((2, 3), 0.1))
    np.testing.assert_allclose(batch[1], ARM.joint_velocity(ARM.home_rad, [0.1, 0.1, 0.1]))


def test_joint_acceleration_reproduces_tool_acceleration():
    q, qd, qdd = ARM.home_rad, np.array([0.3, -0.2, 0.5]), np.array([1.0, 0.5, -0.7])
    a = ARM.jacobian(q)[:3] @ qdd + ARM.jacobian_dot_qd(q, qd)
    np.testing.assert_allclose(ARM.joint_acceleration(q, qd, a), qdd, atol=1e-12)


# -- numeric inverse kinematics -------------------------------------------------------------------


@given(joint_angles)
def test_ik_numeric_from_the_closed_form_seed_reaches_1e_9(q):
    p = ARM.fk(q)
    result = ARM.ik_numeric(p)
    assert result.converged
    assert result.error_m < 1e-9
    np.testing.assert_allclose(ARM.fk(result.q), p, atol=1e-9)
    assert ARM.within_limits(result.q)


def test_ik_numeric_iterates_from_an_arbitrary_start():
    rng = np.random.default_rng(3)
    q_true = rng.uniform([-1.2, 0.2, -0.8], [1.2, 1.6, 1.0], (200, 3))
    p = ARM.fk(q_true)
    result = ARM.ik_numeric(p, q0=ARM.home_rad)
    assert result.q.shape == (200, 3)
    assert (result.iterations > 0).all()
    assert result.converged.mean() > 0.95
    assert (result.error_m[result.converged] < 1e-9).all()
    assert ARM.within_limits(result.q).all()
    single = ARM.ik_numeric(p[0], q0=ARM.home_rad)
    np.testing.assert_allclose(single.q, result.q[0], atol=1e-12)
    assert single.iterations == result.iterations[0]


def test_ik_numeric_restart_escapes_the_base_limit_minimum():
    # Over the top, behind the base: from home the base runs into its limit and stalls.
    p = ARM.fk(np.radians([24.0, 130.1, 65.0]))
    stuck = ARM.ik_numeric(p, q0=ARM.home_rad, restart=False)
    assert not stuck.converged
    assert abs(stuck.q[0]) == pytest.approx(ARM.upper_rad[0])
    result = ARM.ik_numeric(p, q0=ARM.home_rad)
    assert result.converged and result.error_m < 1e-9
    assert result.iterations > stuck.iterations
    np.testing.assert_allclose(ARM.fk(result.q), p, atol=1e-9)


def test_ik_numeric_reports_unreachable_targets_without_raising():
    result = ARM.ik_numeric([0.6, 0.0, 0.1], q0=ARM.home_rad)
    assert not result.converged
    assert result.error_m == pytest.approx(np.hypot(0.6, 0.1 - L1) - ARM.reach_m, abs=1e-4)
    assert ARM.within_limits(result.q)
    with pytest.raises(ValueError, match="finite"):
        ARM.ik_numeric([math.inf, 0.0, 0.0])


@given(joint_angles, joint_angles, st.booleans())
def test_ik_numeric_one_target_takes_the_batch_solvers_steps(q_true, q0, restart):
    # the single-target path runs on floats; it must end where the batch solver does
    p = ARM.fk(q_true)
    single = ARM.ik_numeric(p, q0=q0, restart=restart)
    batch = ARM.ik_numeric(p[None], q0=q0, restart=restart)
    assert single.converged == batch.converged[0]
    assert ARM.within_limits(single.q)
    if single.converged:
        assert single.error_m <= 1e-12
        assert np.linalg.norm(ARM.fk(single.q) - p) <= 1e-12 + 1e-15
    if single.iterations == batch.iterations[0]:
        np.testing.assert_allclose(single.q, batch.q[0], atol=1e-9)
        assert single.error_m == pytest.approx(batch.error_m[0], abs=1e-12)


def test_ik_numeric_takes_lists_and_arrays_alike_and_checks_them():
    p = ARM.fk(np.array([0.3, 0.9, 0.1]))
    from_list = ARM.ik_numeric(p.tolist(), q0=[0.0, 0.5, 0.0])
    from_array = ARM.ik_numeric(p, q0=np.array([0.0, 0.5, 0.0]))
    np.testing.assert_array_equal(from_list.q, from_array.q)
    assert from_list.iterations == from_array.iterations > 0
    with pytest.raises(ValueError, match="finite"):
        ARM.ik_numeric([0.2, math.nan, 0.1], q0=[0.0, 0.5, 0.0])
    with pytest.raises(ValueError, match="q0 must be finite"):
        ARM.ik_numeric(p, q0=[0.0, math.inf, 0.0])
    with pytest.raises(ValueError, match="shape"):
        ARM.ik_numeric(p, q0=[0.0, 0.5])


# -- limits and statics ---------------------------------------------------------------------------


def test_within_and_clip_to_limits():
    q = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 0.0], [-2.0, 0.0, 0.0]])
    np.testing.assert_array_equal(ARM.within_limits(q), [True, False, False])
    clipped = ARM.clip_to_limits(q)
    assert ARM.within_limits(clipped).all()
    np.testing.assert_allclose(clipped[1], [0.0, ARM.upper_rad[1], 0.0])


def _potential(q, payload_kg):
    frames = _frames(ARM, q)
    g = ARM.robot.gravity_m_s2
    energy = 0.0
    for joint, T in zip(ARM.robot.joints, frames, strict=True):
        com = T @ np.array([*joint.link_com_m, 1.0])
        energy += joint.link_mass_kg * g * com[2]
    return energy + payload_kg * g * frames[2][2, 3]


@given(joint_angles, st.floats(0.0, 0.5))
def test_gravity_torques_are_the_gradient_of_potential_energy(q, payload):
    h = 1e-6
    fd = [
        (_potential(q + h * e, payload) - _potential(q - h * e, payload)) / (2 * h)
        for e in np.eye(3)
    ]
    np.testing.assert_allclose(ARM.gravity_torques(q, payload), fd, atol=1e-8)


def test_payload_torque_is_weight_through_the_jacobian():
    q = ARM.home_rad
    extra = ARM.gravity_torques(q, 0.1) - ARM.gravity_torques(q)
    weight = np.array([0.0, 0.0, 0.1 * ARM.robot.gravity_m_s2])
    np.testing.assert_allclose(extra, ARM.jacobian(q)[:3].T @ weight, atol=1e-12)
    with pytest.raises(ValueError, match="payload_kg"):
        ARM.gravity_torques(q, -1.0)


# -- construction ---------------------------------------------------------------------------------


def _with_joint(robot: RobotDescription, i: int, **changes) -> RobotDescription:
    joints = list(robot.joints)
    joints[i] = msgspec.structs.replace(joints[i], **changes)
    return msgspec.structs.replace(robot, joints=tuple(joints))


@pytest.mark.parametrize(
    ("i", "changes", "field"),
    [
        (0, {"alpha_rad": 0.3}, "dh.alpha_deg"),
        (0, {"a_m": 0.02}, "dh.a_m"),
        (1, {"alpha_rad": math.pi / 2}, "dh.alpha_deg"),
        (2, {"d_m": 0.01}, "dh.d_m"),
        (2, {"a_m": 0.0}, "dh.a_m"),
    ],
)
def test_wrong_structure_names_the_joint_and_field(i, changes, field):
    robot = _with_joint(RobotDescription.default(), i, **changes)
    with pytest.raises(KinematicStructureError, match=rf"joints\[{i}\].*{field}"):
        Arm(robot)


def test_arm_exposes_its_description():
    robot = RobotDescription.default()
    arm = Arm(robot)
    assert arm.robot is robot
    np.testing.assert_array_equal(arm.home_rad, robot.home_rad)


@given(arrays(float, (20, 3), elements=st.floats(allow_nan=True, allow_infinity=True)))
def test_ik_on_arbitrary_floats_solves_or_raises_unreachable(p):
    q, ok = ARM.ik(p, return_mask=True)
    assert np.isfinite(q[ok]).all() and np.isnan(q[~ok]).all()
    if ok.any():
        np.testing.assert_allclose(ARM.fk(q[ok]), p[ok], atol=1e-12)
    try:
        ARM.ik(p[0])
    except UnreachableError as error:
        assert error.reasons and not ok[0]


MIRRORED = Arm(
    _with_joint(
        _with_joint(RobotDescription.default(), 0, alpha_rad=-math.pi / 2, theta_offset_rad=0.4),
        1,
        theta_offset_rad=0.2,
    )
)
mirrored_angles = st.tuples(
    *(
        st.floats(float(lo), float(up))
        for lo, up in zip(MIRRORED.lower_rad, MIRRORED.upper_rad, strict=True)
    )
).map(np.array)


@given(mirrored_angles, st.sampled_from(["up", "down"]))
def test_other_dh_signs_and_offsets_round_trip(q, elbow):
    """alpha1 = -90 deg flips the pitch axes; offsets shift every angle: all from the table."""
    p = MIRRORED.fk(q)
    np.testing.assert_allclose(p, _frames(MIRRORED, q)[2][:3, 3], atol=1e-14)
    q_ik, ok = MIRRORED.ik(p, elbow, return_mask=True)
    if ok:
        np.testing.assert_allclose(MIRRORED.fk(q_ik), p, atol=1e-12)
        assert MIRRORED.within_limits(q_ik)
        _, shoulder, elbow_pt, tool = MIRRORED.joint_positions(q_ik)
        r_tool = np.hypot(*tool[:2])
        if r_tool > 1e-3:
            # signed horizontal distances along the target direction, z up: the line test
            s_elbow = np.dot(elbow_pt[:2], tool[:2]) / r_tool
            line_z = shoulder[2] + (tool[2] - shoulder[2]) * s_elbow / r_tool
            gap = elbow_pt[2] - line_z
            if abs(gap) > 1e-9:
                assert (gap > 0) == (elbow == "up")
    assert MIRRORED.ik_numeric(p).converged
