"""Trajectories: boundary conditions, via points, limits of the minimum-time helper, task space."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.kinematics import Arm, UnreachableError
from arborist.motion import (
    TaskSpaceTrajectory,
    ViaPointPath,
    cubic,
    fastest,
    min_duration,
    quintic,
    trapezoid,
)

ARM = Arm.default()
ROBOT = ARM.robot

vec3 = st.tuples(*[st.floats(-2.0, 2.0)] * 3).map(np.array)
durations = st.floats(0.05, 10.0)


def _close(a, b, tol=1e-9):
    np.testing.assert_allclose(a, b, rtol=0, atol=tol)


@given(vec3, vec3, vec3, vec3, durations)
def test_cubic_meets_its_boundary_conditions(q0, qf, v0, vf, T):
    traj = cubic(q0, qf, T, v0, vf)
    (p_start, v_start, _), (p_end, v_end, _) = traj.sample(0.0), traj.sample(T)
    scale = 1 + np.abs(v0).max() + np.abs(vf).max()
    _close(p_start, q0)
    _close(p_end, qf, 1e-9 * scale * (1 + T))
    _close(v_start, v0)
    _close(v_end, vf, 1e-8 * scale)
    assert traj.duration == T


@given(vec3, vec3, vec3, vec3, durations)
def test_quintic_meets_position_velocity_and_acceleration_conditions(q0, qf, v0, a0, T):
    vf, af = -v0, 0.5 * a0
    traj = quintic(q0, qf, T, v0, vf, a0, af)
    start, end = traj.sample(0.0), traj.sample(T)
    scale = (1 + np.abs(v0).max() + np.abs(a0).max()) * (1 + T) ** 2
    for got, want in zip(start, (q0, v0, a0), strict=True):
        _close(got, want, 1e-9 * scale)
    for got, want in zip(end, (qf, vf, af), strict=True):
        _close(got, want, 1e-7 * scale)


def test_velocity_and_acceleration_are_derivatives_of_position():
    traj = quintic([0, 0, 0], [1, -0.5, 2], 2.0, v0=[0.1, 0, 0], af=[0, 0.3, 0])
    t = np.linspace(0.1, 1.9, 19)
    h = 1e-5
    pos = lambda s: traj.sample(s)[0]  # noqa: E731
    _, vel, acc = traj.sample(t)
    _close(vel, (pos(t + h) - pos(t - h)) / (2 * h), 1e-7)
    _close(acc, (traj.sample(t + h)[1] - traj.sample(t - h)[1]) / (2 * h), 1e-6)


def test_sample_shapes_and_clamping():
    traj = cubic([0, 0, 0], [1, 2, 3], 2.0)
    pos, vel, acc = traj.sample(np.array([-1.0, 0.0, 1.0, 2.0, 5.0]))
    assert pos.shape == vel.shape == acc.shape == (5, 3)
    _close(pos[0], [0, 0, 0])
    _close(pos[-1], [1, 2, 3])
    _close(vel[[0, -1]], 0.0)
    assert traj.sample(1.0)[0].shape == (3,)
    assert traj.sample(np.zeros((2, 4)))[0].shape == (2, 4, 3)
    with pytest.raises(ValueError, match="finite"):
        traj.sample(np.nan)


def test_bad_inputs_are_clear_errors():
    with pytest.raises(ValueError, match="duration"):
        cubic([0, 0, 0], [1, 1, 1], 0.0)
    with pytest.raises(ValueError, match=r"qf must have shape \(3,\)"):
        quintic([0, 0, 0], [1, 1], 1.0)
    with pytest.raises(ValueError, match="strictly increase"):
        ViaPointPath([[0, 0], [1, 1], [2, 2]], [0.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="profile"):
        min_duration([0], [1], 1.0, 1.0, "sine")


@given(vec3, vec3, st.floats(0.2, 3.0), st.floats(0.5, 10.0))
def test_trapezoid_boundaries_and_synchronised_arrival(q0, qf, v_max, a_max):
    traj = trapezoid(q0, qf, v_max, a_max)
    T = traj.duration
    (p0, v0, _), (p1, v1, _) = traj.sample(0.0), traj.sample(T)
    _close(p0, q0)
    _close(p1, qf, 1e-9)
    _close(v0, 0.0)
    _close(v1, 0.0, 1e-9)
    t = np.linspace(0, T, 2001)
    _, vel, acc = traj.sample(t)
    assert np.abs(vel).max() <= v_max * (1 + 1e-9)
    assert np.abs(acc).max() <= a_max * (1 + 1e-9)
    # Position is the integral of velocity (trapezoid rule on a fine grid).
    integral = q0 + np.sum((vel[1:] + vel[:-1]) / 2 * np.diff(t)[:, None], axis=0)
    _close(integral, qf, 1e-3 * (1 + np.abs(qf - q0).max()))


def test_trapezoid_with_a_given_duration_and_too_short_duration():
    traj = trapezoid([0, 0, 0], [1, 0.5, 0], 2.0, 8.0, duration=3.0)
    assert traj.duration == 3.0
    _close(traj.sample(3.0)[0], [1, 0.5, 0])
    with pytest.raises(ValueError, match="shorter than the fastest"):
        trapezoid([0, 0, 0], [1, 0, 0], 2.0, 8.0, duration=0.1)


@given(
    st.tuples(
        *(
            st.floats(float(lo), float(up))
            for lo, up in zip(ARM.lower_rad, ARM.upper_rad, strict=True)
        )
    ),
    st.tuples(
        *(
            st.floats(float(lo), float(up))
            for lo, up in zip(ARM.lower_rad, ARM.upper_rad, strict=True)
        )
    ),
    st.sampled_from(["cubic", "quintic", "trapezoid"]),
)
def test_fastest_respects_the_robots_limits_and_is_tight(q0, qf, profile):
    q0, qf = np.array(q0), np.array(qf)
    if np.abs(qf - q0).max() < 1e-6:
        return
    traj = fastest(q0, qf, ROBOT, profile)
    t = np.linspace(0, traj.duration, 4001)
    _, vel, acc = traj.sample(t)
    v_ratio = np.abs(vel).max(axis=0) / ROBOT.max_velocity_rad_s
    a_ratio = np.abs(acc).max(axis=0) / ROBOT.max_accel_rad_s2
    assert v_ratio.max() <= 1 + 1e-9
    assert a_ratio.max() <= 1 + 1e-9
    # Minimal: some joint is at (the sampled approximation of) a limit.
    assert max(v_ratio.max(), a_ratio.max()) > 0.99
    _close(traj.sample(traj.duration)[0], qf, 1e-9)
    assert traj.duration == pytest.approx(
        min_duration(q0, qf, ROBOT.max_velocity_rad_s, ROBOT.max_accel_rad_s2, profile)
    )


@pytest.mark.parametrize("kind", ["cubic", "quintic"])
def test_via_point_path_passes_through_points_with_continuous_motion(kind):
    points = np.array([[0.0, 0.0, 0.0], [0.5, 1.0, -0.2], [1.0, 0.5, 0.3], [0.2, 0.0, 0.0]])
    times = np.array([0.0, 1.0, 2.5, 4.0])
    path = ViaPointPath(points, times, kind)
    pos, vel, acc = path.sample(times)
    _close(pos, points)
    _close(vel[[0, -1]], 0.0)
    if kind == "quintic":
        _close(acc, 0.0, 1e-9)
    # joint 1 rises then falls at the via point at t = 1.0: velocity there is zero
    assert vel[1, 1] == pytest.approx(0.0, abs=1e-12)
    # joint 0 keeps rising through t = 1.0: mean of the neighbouring slopes
    assert vel[1, 0] == pytest.approx(0.5 * (0.5 / 1.0 + 0.5 / 1.5))
    eps = 1e-9
    for t in times[1:-1]:
        before, after = path.sample(t - eps), path.sample(t + eps)
        _close(before[0], after[0], 1e-8)
        _close(before[1], after[1], 1e-7)
        if kind == "quintic":
            _close(before[2], after[2], 1e-6)


def test_task_space_path_moves_the_tool_along_the_cartesian_path():
    p0 = ARM.fk(ARM.home_rad)
    pf = np.array([0.15, 0.12, 0.05])
    path = cubic(p0, pf, 2.0)
    traj = TaskSpaceTrajectory(ARM, path, "up")
    t = np.linspace(0.0, 2.0, 41)
    q, qd, qdd = traj.sample(t)
    p, v, a = traj.sample_tool(t)
    _close(ARM.fk(q), p, 1e-12)
    _close(np.einsum("tij,tj->ti", ARM.jacobian(q)[:, :3], qd), v, 1e-10)
    tool_acc = np.einsum("tij,tj->ti", ARM.jacobian(q)[:, :3], qdd) + ARM.jacobian_dot_qd(q, qd)
    _close(tool_acc, a, 1e-9)
    _close(q[0], ARM.home_rad, 1e-12)
    _close(qd[[0, -1]], 0.0, 1e-12)
    # Along a straight Cartesian line the tool stays on the line.
    direction = (pf - p0) / np.linalg.norm(pf - p0)
    off_line = (p - p0) - np.outer((p - p0) @ direction, direction)
    _close(off_line, 0.0, 1e-12)


def test_task_space_through_via_points_and_unreachable_paths():
    points = np.array([ARM.fk(ARM.home_rad), [0.2, 0.0, 0.1], [0.15, -0.1, 0.2]])
    traj = TaskSpaceTrajectory(ARM, ViaPointPath(points, [0.0, 1.0, 2.0], "quintic"))
    q = traj.sample(np.array([0.0, 1.0, 2.0]))[0]
    _close(ARM.fk(q), points, 1e-12)
    with pytest.raises(UnreachableError, match="leaves the workspace") as info:
        TaskSpaceTrajectory(ARM, cubic(points[0], [0.5, 0.0, 0.1], 1.0), check_samples=101)
    err = info.value
    assert err.indices[-1] == (100,)  # the end of the path is out of reach
    assert len(err.reasons) == len(err.indices) == err.mask.sum()
    assert "exceeds reach" in err.reasons[-1]
