"""Kinematics of a 3-DoF elbow arm (base yaw, two parallel pitch joints), vectorised over batches.

Every function takes one configuration, shape (3,), or a batch with any leading dimensions,
shape (..., 3), and loops over points only inside numpy. Single 1-D inputs take a scalar fast path
built on the math module (numpy's per-call overhead dominates there); both paths give the same
numbers and the tests hold them to it. Conventions, frames, the elbow choice and which functions
raise or damp are in docs/kinematics.md.

Units: joint angles in rad, positions in m, velocities in rad/s and m/s, torques in N·m.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import msgspec
import numpy as np

from arborist.robot import RobotDescription, load_robot

__all__ = [
    "Arm",
    "IKResult",
    "KinematicStructureError",
    "UnreachableError",
]

Elbow = Literal["up", "down"]

_TWO_PI = 2.0 * math.pi
_ANGLE_TOL_RAD = 1e-9  # round-off allowed at a joint limit; values inside it are clipped
_REACH_TOL_M = 1e-12  # round-off allowed at the workspace boundary
_STRUCTURE_TOL = 1e-9
_AXIS_TOL_M = 1e-12  # a target this close to the base axis is on it: base angle 0, no turn-round
_MU_GROWTH = 10.0  # ik_numeric's damping growth on a first rejected step (squares on each next)
_MIN_IMPROVEMENT = 1.0 - 1e-9  # a step is kept if it scales the error by less than this


class UnreachableError(ValueError):
    """A target is outside the workspace or needs a joint outside its limits.

    For a batch, ``mask`` (leading shape of the input, True where the point failed),
    ``indices`` (one index tuple per failed point, ``()`` for a single target) and ``reasons``
    (one message per failed point, in the same order) say which points failed and why.
    """

    def __init__(
        self, message: str, mask: np.ndarray, indices: list[tuple[int, ...]], reasons: list[str]
    ):
        super().__init__(message)
        self.mask = mask
        self.indices = indices
        self.reasons = reasons


class KinematicStructureError(ValueError):
    """The robot description is not a base-yaw plus two-parallel-pitch-joint arm."""


class IKResult(msgspec.Struct, frozen=True):
    """Result of `Arm.ik_numeric`: per target the joint angles and how the solver converged.

    For a single target the fields are scalars (q has shape (3,)); for a batch they are arrays
    with the batch's leading shape. ``error_m`` is the remaining tool position error in m.
    """

    q: np.ndarray
    converged: bool | np.ndarray
    iterations: int | np.ndarray
    error_m: float | np.ndarray


def _wrap_into(q: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """Shift angles by multiples of 2π into [lower - tol, lower - tol + 2π)."""
    base = lower - _ANGLE_TOL_RAD
    d = q - base
    d -= _TWO_PI * np.floor(d * (1.0 / _TWO_PI))  # as np.mod, about twice as fast
    d += base
    return d


def _wrap_scalar(q: float, lower: float) -> float:
    base = lower - _ANGLE_TOL_RAD
    return base + (q - base) % _TWO_PI


class Arm:
    """The arm's kinematics, built from a robot description.

    The DH table, joint limits and masses come from ``robot`` (an
    `arborist.robot.RobotDescription`); nothing about the arm is hard-coded here. The closed forms
    need the structure of the RBE 3001 arm: joint 1 a yaw about the base z axis with
    α1 = ±90° and a1 = 0, joints 2 and 3 parallel (α2 = α3 = 0, d2 = d3 = 0) with links a2, a3 > 0.
    Any other table raises `KinematicStructureError` naming the joint and field.
    """

    def __init__(self, robot: RobotDescription):
        self.robot = robot
        self._check_structure(robot)
        j1, j2, j3 = robot.joints
        self.d1_m = j1.d_m
        self.a2_m = j2.a_m
        self.a3_m = j3.a_m
        self._s_alpha = 1.0 if j1.alpha_rad > 0 else -1.0
        self._off1, self._off2, self._off3 = (float(j.theta_offset_rad) for j in robot.joints)
        self.lower_rad = robot.lower_rad
        self.upper_rad = robot.upper_rad
        self.lower_rad.setflags(write=False)
        self.upper_rad.setflags(write=False)
        self._lower = tuple(float(v) for v in self.lower_rad)
        self._upper = tuple(float(v) for v in self.upper_rad)
        self.names = tuple(j.name for j in robot.joints)
        self.reach_m = self.a2_m + self.a3_m
        self.min_reach_m = abs(self.a2_m - self.a3_m)
        self._gravity = self._gravity_terms(robot)

    # -- construction ---------------------------------------------------------------------------

    @classmethod
    def default(cls) -> Arm:
        """The RBE 3001 arm shipped with arborist."""
        return cls(RobotDescription.default())

    @classmethod
    def from_yaml(cls, path: str | Path) -> Arm:
        """An arm from a robot description file (or a built-in robot name)."""
        return cls(load_robot(path))

    @property
    def home_rad(self) -> np.ndarray:
        """The description's home pose, rad, shape (3,)."""
        return self.robot.home_rad

    def __repr__(self) -> str:
        return f"Arm({self.robot.name!r}: d1={self.d1_m} m, a2={self.a2_m} m, a3={self.a3_m} m)"

    @staticmethod
    def _check_structure(robot: RobotDescription) -> None:
        def fail(i: int, field: str, value: float, need: str) -> KinematicStructureError:
            joint = robot.joints[i]
            return KinematicStructureError(
                f"{robot.source}: joints[{i}] ('{joint.name}') {field} is {value:g}; the arm "
                f"kinematics need {need} (base yaw, then two parallel pitch joints)"
            )

        if len(robot.joints) != 3:
            raise KinematicStructureError(
                f"{robot.source}: the arm kinematics need 3 joints, got {len(robot.joints)}"
            )
        j1, j2, j3 = robot.joints
        if abs(abs(j1.alpha_rad) - math.pi / 2) > _STRUCTURE_TOL:
            raise fail(0, "dh.alpha_deg", math.degrees(j1.alpha_rad), "+90 or -90")
        if abs(j1.a_m) > _STRUCTURE_TOL:
            raise fail(0, "dh.a_m", j1.a_m, "0")
        for i, joint in ((1, j2), (2, j3)):
            if abs(joint.alpha_rad) > _STRUCTURE_TOL:
                raise fail(i, "dh.alpha_deg", math.degrees(joint.alpha_rad), "0")
            if abs(joint.d_m) > _STRUCTURE_TOL:
                raise fail(i, "dh.d_m", joint.d_m, "0")
            if joint.a_m <= 0:
                raise fail(i, "dh.a_m", joint.a_m, "a link length > 0")

    # -- limits ---------------------------------------------------------------------------------

    def within_limits(self, q: np.ndarray, tol_rad: float = 0.0) -> np.ndarray:
        """True where every joint angle lies in its limits (widened by tol_rad); shape (...)."""
        q = np.asarray(q, dtype=float)
        ok = (q >= self.lower_rad - tol_rad) & (q <= self.upper_rad + tol_rad)
        return np.all(ok, axis=-1)

    def clip_to_limits(self, q: np.ndarray) -> np.ndarray:
        """Joint angles clipped into their limits, rad, same shape as q."""
        return np.clip(np.asarray(q, dtype=float), self.lower_rad, self.upper_rad)

    # -- forward kinematics -----------------------------------------------------------------------

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tool position in m, shape (..., 3), for joint angles q in rad, shape (..., 3).

        The seed's fwkin3001: the product of the three DH transforms. At q = 0 on the RBE 3001
        arm the tool is at (L2, 0, L1 - L3).
        """
        q = _as_points(q, "q")
        if q.ndim == 1:
            return np.array(self._fk_scalar(*q.tolist()))
        th1 = q[..., 0] + self._off1
        b2 = q[..., 1] + self._off2
        b3 = b2 + q[..., 2] + self._off3
        u = self.a2_m * np.cos(b2) + self.a3_m * np.cos(b3)
        v = self.a2_m * np.sin(b2) + self.a3_m * np.sin(b3)
        out = np.empty(q.shape)
        out[..., 0] = np.cos(th1) * u
        out[..., 1] = np.sin(th1) * u
        out[..., 2] = self.d1_m + self._s_alpha * v
        return out

    def _fk_scalar(self, q1: float, q2: float, q3: float) -> tuple[float, float, float]:
        th1 = q1 + self._off1
        b2 = q2 + self._off2
        b3 = b2 + q3 + self._off3
        u = self.a2_m * math.cos(b2) + self.a3_m * math.cos(b3)
        v = self.a2_m * math.sin(b2) + self.a3_m * math.sin(b3)
        return (math.cos(th1) * u, math.sin(th1) * u, self.d1_m + self._s_alpha * v)

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of the base, joint 2, joint 3 and the tool in m, shape (..., 4, 3)."""
        q = _as_points(q, "q")
        th1 = q[..., 0] + self._off1
        b2 = q[..., 1] + self._off2
        b3 = b2 + q[..., 2] + self._off3
        c1, s1 = np.cos(th1), np.sin(th1)
        u2, v2 = self.a2_m * np.cos(b2), self.a2_m * np.sin(b2)
        u3 = u2 + self.a3_m * np.cos(b3)
        v3 = v2 + self.a3_m * np.sin(b3)
        out = np.zeros((*q.shape[:-1], 4, 3))
        out[..., 1, 2] = self.d1_m
        out[..., 2, 0] = c1 * u2
        out[..., 2, 1] = s1 * u2
        out[..., 2, 2] = self.d1_m + self._s_alpha * v2
        out[..., 3, 0] = c1 * u3
        out[..., 3, 1] = s1 * u3
        out[..., 3, 2] = self.d1_m + self._s_alpha * v3
        return out

    # -- closed-form inverse kinematics ---------------------------------------------------------

    def ik(
        self, p: np.ndarray, elbow: Elbow = "up", *, return_mask: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Joint angles in rad, shape (..., 3), that put the tool at p in m, shape (..., 3).

        The geometric closed form (the seed's ikin3001). ``elbow="up"`` puts the elbow above the
        line from the shoulder to the target, ``"down"`` below it. The base faces the target; if
        that base angle is outside its limits, the arm reaches over the top (base turned by
        180°, shoulder past vertical) when that is within limits. On the base axis (x = y = 0)
        the base angle is arbitrary and 0 (plus the DH offset) is chosen; there the two elbows
        are mirror images, so if the requested one breaks a limit its mirror is returned.

        Raises `UnreachableError` if any target is out of reach or needs a joint outside its
        limits; the message says which limit and by how much, and the error lists the failing
        points. With ``return_mask=True`` nothing is raised: returns ``(q, ok)`` where ok has
        the leading shape and the rows of q where ok is False are NaN, so that they cannot be
        sent to the arm by accident. The returned angles are always within limits.
        """
        sign = _elbow_sign(elbow)
        p = _as_points(p, "p", allow_nonfinite=True)
        if p.ndim == 1 and not return_mask:
            x, y, z = p.tolist()
            q = self._ik_scalar(x, y, z, sign)
            if q is not None:
                return np.array(q)
        flat = p.reshape(-1, 3)
        q, ok = self._ik_batch(flat, sign)
        if return_mask:
            q[~ok] = np.nan
            return q.reshape(p.shape), ok.reshape(p.shape[:-1])
        if not ok.all():
            raise self._unreachable(flat, ok, p.shape[:-1], elbow)
        return q.reshape(p.shape)

    def _ik_scalar(self, x: float, y: float, z: float, sign: float) -> tuple | None:
        """The closed form for one target, or None if it fails (the batch path then explains)."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return None
        a2, a3 = self.a2_m, self.a3_m
        r = math.sqrt(x * x + y * y)  # exactly the batch path's arithmetic, so both agree
        if r <= _AXIS_TOL_M:  # on the axis: base angle 0
            r, x, y = 0.0, 1.0, 0.0
        v = self._s_alpha * (z - self.d1_m)
        dist = math.hypot(r, v)
        if dist > self.reach_m + _REACH_TOL_M or dist < self.min_reach_m - _REACH_TOL_M:
            return None
        cg = min(1.0, max(-1.0, (dist * dist - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)))
        sg_abs = math.sqrt(max(0.0, 1.0 - cg * cg))
        heading = math.atan2(y, x)
        (lo1, lo2, lo3), (up1, up2, up3) = self._lower, self._upper
        for branch in (1.0, -1.0):
            shift = math.pi if branch < 0 and r > 0 else 0.0  # on the axis: mirror, same base
            q1 = _wrap_scalar(heading + shift - self._off1, lo1)
            if q1 > up1 + _ANGLE_TOL_RAD:
                continue
            sg = -self._s_alpha * branch * sign * sg_abs
            gamma = math.atan2(sg, cg)
            b2 = math.atan2(v, branch * r) - math.atan2(a3 * sg, a2 + a3 * cg)
            q2 = _wrap_scalar(b2 - self._off2, lo2)
            q3 = _wrap_scalar(gamma - self._off3, lo3)
            if q2 > up2 + _ANGLE_TOL_RAD or q3 > up3 + _ANGLE_TOL_RAD:
                continue
            return (
                min(max(q1, lo1), up1),
                min(max(q2, lo2), up2),
                min(max(q3, lo3), up3),
            )
        return None

    def _branch(
        self,
        r: np.ndarray,
        v: np.ndarray,
        cg: np.ndarray,
        sg_abs: np.ndarray,
        heading: np.ndarray,
        branch: float,
        sign: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Candidate joint angles, shape (3, N) (one contiguous row per joint, for speed),
        wrapped into [lower, lower + 2π), and the mask of candidates within all limits."""
        a2, a3 = self.a2_m, self.a3_m
        q = np.empty((3, r.shape[0]))
        if branch > 0:
            np.subtract(heading, self._off1, out=q[0])
        else:  # turn the base round; on the axis (r = 0) keep it: the mirrored elbow, same base
            q[0] = heading + (np.where(r > 0, math.pi, 0.0) - self._off1)
        sg = (-self._s_alpha * branch * sign) * sg_abs
        q[2] = np.arctan2(sg, cg)
        q[2] -= self._off3
        q[1] = np.arctan2(v, branch * r)
        q[1] -= np.arctan2(a3 * sg, a2 + a3 * cg)
        q[1] -= self._off2
        q = _wrap_into(q, self.lower_rad[:, None])
        up = self._upper
        ok = q[0] <= up[0] + _ANGLE_TOL_RAD
        ok &= q[1] <= up[1] + _ANGLE_TOL_RAD
        ok &= q[2] <= up[2] + _ANGLE_TOL_RAD
        return q, ok

    def _ik_geometry(self, flat: np.ndarray) -> tuple[np.ndarray, ...]:
        """Planar quantities of each target: radius, height, distance, cos and |sin| of elbow."""
        x, y, z = flat[:, 0], flat[:, 1], flat[:, 2]
        r = np.sqrt(x * x + y * y)  # np.hypot is several times slower
        on_axis = r <= _AXIS_TOL_M
        if on_axis.any():  # base angle 0 there, as in the scalar path
            r = np.where(on_axis, 0.0, r)
            x = np.where(on_axis, 1.0, x)
            y = np.where(on_axis, 0.0, y)
        v = self._s_alpha * (z - self.d1_m)
        d2 = r * r + v * v
        a2, a3 = self.a2_m, self.a3_m
        cg = np.clip((d2 - (a2 * a2 + a3 * a3)) / (2.0 * a2 * a3), -1.0, 1.0)
        sg_abs = np.sqrt(1.0 - cg * cg)
        return x, y, r, v, np.sqrt(d2), cg, sg_abs

    def _ik_batch(self, flat: np.ndarray, sign: float) -> tuple[np.ndarray, np.ndarray]:
        with np.errstate(invalid="ignore", over="ignore"):
            x, y, r, v, dist, cg, sg_abs = self._ik_geometry(flat)
            heading = np.arctan2(y, x)
            in_reach = (dist <= self.reach_m + _REACH_TOL_M) & (
                dist >= self.min_reach_m - _REACH_TOL_M
            )  # False for NaN and infinite targets too
            q, ok = self._branch(r, v, cg, sg_abs, heading, 1.0, sign)
            retry = np.flatnonzero(in_reach & ~ok)
            if retry.size:
                qb, okb = self._branch(
                    r[retry], v[retry], cg[retry], sg_abs[retry], heading[retry], -1.0, sign
                )
                q[:, retry[okb]] = qb[:, okb]
                ok[retry[okb]] = True
            ok &= in_reach
        return np.clip(q.T, self.lower_rad, self.upper_rad), ok

    def _unreachable(
        self, flat: np.ndarray, ok: np.ndarray, lead: tuple[int, ...], elbow: str
    ) -> UnreachableError:
        bad = np.flatnonzero(~ok)
        reasons = self._reasons(flat[bad], _elbow_sign(elbow), elbow)
        indices = [tuple(int(i) for i in np.unravel_index(k, lead)) for k in bad]
        total = flat.shape[0]
        if not lead:
            message = reasons[0]
        else:
            shown = "; ".join(
                f"{idx}: {why}" for idx, why in zip(indices[:3], reasons[:3], strict=True)
            )
            more = f"; and {len(bad) - 3} more" if len(bad) > 3 else ""
            message = f"{len(bad)} of {total} targets unreachable: {shown}{more}"
        return UnreachableError(message, ~ok.reshape(lead), indices, reasons)

    def _reasons(self, pts: np.ndarray, sign: float, elbow: str) -> list[str]:
        """One message per failed target: the reach or joint limit it breaks, and by how much."""
        with np.errstate(invalid="ignore", over="ignore"):
            x, y, r, v, dist, cg, sg_abs = self._ik_geometry(pts)
            heading = np.arctan2(y, x)
            qf = self._branch(r, v, cg, sg_abs, heading, 1.0, sign)[0].T
            qb = self._branch(r, v, cg, sg_abs, heading, -1.0, sign)[0].T
        reasons = []
        for k, point in enumerate(pts):
            where = f"target ({point[0]:.4f}, {point[1]:.4f}, {point[2]:.4f}) m"
            if not np.all(np.isfinite(point)):
                reasons.append(f"{where} is not finite")
            elif dist[k] > self.reach_m:
                reasons.append(
                    f"{where}: {dist[k]:.4f} m from the shoulder exceeds reach "
                    f"{self.reach_m:.4f} m by {dist[k] - self.reach_m:.4f} m"
                )
            elif dist[k] < self.min_reach_m:
                reasons.append(
                    f"{where}: {dist[k]:.4f} m from the shoulder is inside the minimum reach "
                    f"{self.min_reach_m:.4f} m by {self.min_reach_m - dist[k]:.4f} m"
                )
            else:
                front_base_ok = qf[k, 0] <= self._upper[0] + _ANGLE_TOL_RAD
                back_base_ok = qb[k, 0] <= self._upper[0] + _ANGLE_TOL_RAD
                q = qb[k] if (back_base_ok and not front_base_ok) else qf[k]
                reasons.append(f"{where}, elbow {elbow}: {self._limit_violation(q)}")
        return reasons

    def _limit_violation(self, q: np.ndarray) -> str:
        """Describe the first joint of q (wrapped into [lower, lower + 2π)) outside its limits."""
        for i, name in enumerate(self.names):
            lo, up = self._lower[i], self._upper[i]
            if q[i] <= up + _ANGLE_TOL_RAD:
                continue
            over = q[i] - up
            under = lo - (q[i] - _TWO_PI)
            if over <= under:
                angle, side, limit, by = q[i], "exceeds upper", up, over
            else:
                angle, side, limit, by = q[i] - _TWO_PI, "is below lower", lo, under
            return (
                f"{name} angle {math.degrees(angle):.1f} deg {side} limit "
                f"{math.degrees(limit):.1f} deg by {math.degrees(by):.1f} deg"
            )
        return "no joint solution within limits"  # pragma: no cover - ok implies a solution

    # -- differential kinematics ----------------------------------------------------------------

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian in the base frame, shape (..., 6, 3): rows vx, vy, vz, wx, wy, wz.

        The seed's jacob0: column i is (z_{i-1} × (p_tool - p_{i-1}), z_{i-1}); linear rows in
        m/rad, angular rows dimensionless (rad/s per rad/s).
        """
        q = _as_points(q, "q")
        if q.ndim == 1:
            return np.array(self._jacobian_scalar(*q.tolist()))
        th1 = q[..., 0] + self._off1
        b2 = q[..., 1] + self._off2
        b3 = b2 + q[..., 2] + self._off3
        c1, s1 = np.cos(th1), np.sin(th1)
        u3, v3 = self.a3_m * np.cos(b3), self.a3_m * np.sin(b3)
        u = self.a2_m * np.cos(b2) + u3
        v = self.a2_m * np.sin(b2) + v3
        sa = self._s_alpha
        J = np.zeros((*q.shape[:-1], 6, 3))
        J[..., 0, 0] = -s1 * u
        J[..., 1, 0] = c1 * u
        J[..., 0, 1] = -c1 * v
        J[..., 1, 1] = -s1 * v
        J[..., 2, 1] = sa * u
        J[..., 0, 2] = -c1 * v3
        J[..., 1, 2] = -s1 * v3
        J[..., 2, 2] = sa * u3
        J[..., 5, 0] = 1.0
        J[..., 3, 1] = J[..., 3, 2] = sa * s1
        J[..., 4, 1] = J[..., 4, 2] = -sa * c1
        return J

    def _jacobian_scalar(self, q1: float, q2: float, q3: float) -> list[list[float]]:
        th1 = q1 + self._off1
        b2 = q2 + self._off2
        b3 = b2 + q3 + self._off3
        c1, s1 = math.cos(th1), math.sin(th1)
        u3, v3 = self.a3_m * math.cos(b3), self.a3_m * math.sin(b3)
        u = self.a2_m * math.cos(b2) + u3
        v = self.a2_m * math.sin(b2) + v3
        sa = self._s_alpha
        return [
            [-s1 * u, -c1 * v, -c1 * v3],
            [c1 * u, -s1 * v, -s1 * v3],
            [0.0, sa * u, sa * u3],
            [0.0, sa * s1, sa * s1],
            [0.0, -sa * c1, -sa * c1],
            [1.0, 0.0, 0.0],
        ]

    def tool_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Tool twist (vx, vy, vz in m/s; wx, wy, wz in rad/s), shape (..., 6): fwDiffKin.

        J(q) @ qd for joint rates qd in rad/s. Defined everywhere, singular or not.
        """
        qd = _as_points(qd, "qd")
        return np.einsum("...ij,...j->...i", self.jacobian(q), qd)

    def joint_velocity(
        self,
        q: np.ndarray,
        v: np.ndarray,
        *,
        singular_threshold_m: float = 0.01,
        max_damping_m: float = 0.01,
    ) -> np.ndarray:
        """Joint rates in rad/s, shape (..., 3), that give the tool linear velocity v in m/s.

        The seed's invDiffKin on the 3×3 position Jacobian (a 3-DoF arm controls position only).
        Damped, never raising: where the smallest singular value σ of the position Jacobian is at
        least ``singular_threshold_m`` the result is the exact inverse; below it, damped least
        squares with λ² = (1 - (σ/threshold)²)·max_damping_m² (Nakamura-Hanafusa), so joint rates
        stay bounded at the singularities (tool on the base axis, arm straight or folded) at the
        cost of not following v exactly there.
        """
        v = _as_points(v, "v")
        Jv = self.jacobian(q)[..., :3, :]
        U, s, Vt = np.linalg.svd(Jv)
        s_min = s[..., -1:]
        lam2 = np.where(
            s_min < singular_threshold_m,
            (1.0 - (s_min / singular_threshold_m) ** 2) * max_damping_m**2,
            0.0,
        )
        gain = s / (s * s + lam2)
        coeff = np.einsum("...ji,...j->...i", U, v) * gain
        return np.einsum("...ji,...j->...i", Vt, coeff)

    def jacobian_dot_qd(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The velocity-product term J̇(q, qd)·qd of the tool acceleration, m/s², shape (..., 3).

        Tool acceleration is J·qdd + J̇·qd; task-space trajectories use this to find qdd.
        """
        q = _as_points(q, "q")
        qd = _as_points(qd, "qd")
        th1 = q[..., 0] + self._off1
        b2 = q[..., 1] + self._off2
        b3 = b2 + q[..., 2] + self._off3
        w1, w2 = qd[..., 0], qd[..., 1]
        w3 = w2 + qd[..., 2]
        c1, s1 = np.cos(th1), np.sin(th1)
        c2, s2, c3, s3 = np.cos(b2), np.sin(b2), np.cos(b3), np.sin(b3)
        a2, a3 = self.a2_m, self.a3_m
        u = a2 * c2 + a3 * c3
        du = -a2 * s2 * w2 - a3 * s3 * w3
        ddu = -a2 * c2 * w2 * w2 - a3 * c3 * w3 * w3
        ddv = -a2 * s2 * w2 * w2 - a3 * s3 * w3 * w3
        out = np.empty(np.broadcast_shapes(q.shape, qd.shape))
        out[..., 0] = -c1 * u * w1 * w1 - 2.0 * s1 * w1 * du + c1 * ddu
        out[..., 1] = -s1 * u * w1 * w1 + 2.0 * c1 * w1 * du + s1 * ddu
        out[..., 2] = self._s_alpha * ddv
        return out

    def joint_acceleration(
        self, q: np.ndarray, qd: np.ndarray, a: np.ndarray, **damping: float
    ) -> np.ndarray:
        """Joint accelerations in rad/s², shape (..., 3), giving tool acceleration a in m/s².

        Solves J·qdd = a - J̇·qd with the same damping as `joint_velocity` (keyword arguments
        are passed on to it).
        """
        a = _as_points(a, "a")
        return self.joint_velocity(q, a - self.jacobian_dot_qd(q, qd), **damping)

    # -- numeric inverse kinematics -------------------------------------------------------------

    def ik_numeric(
        self,
        p: np.ndarray,
        q0: np.ndarray | None = None,
        *,
        elbow: Elbow = "up",
        tol_m: float = 1e-12,
        max_iterations: int = 100,
        restart: bool = True,
    ) -> IKResult:
        """Iterative IK (the seed's numInvKinAlg), projected Levenberg-Marquardt within limits.

        Each iteration solves (JᵀJ + μI)·δ = Jᵀe for the position error e, with joints that sit
        at a limit and would be pushed past it held fixed; the step is kept only if the error
        falls by more than a relative 1e-9 (then μ shrinks tenfold), else μ grows by a factor
        that squares with each rejection in a row (10, 100, 10⁴, ...), so that a stall reaches
        the stop in a few steps. It stops when the error is below tol_m, when μ exceeds 1e6 m²
        (a local minimum, or the target is out of reach) or after max_iterations. No step-size
        fudge factor is needed. If that run stalls and ``restart`` is true, it runs once more
        from the start's shape mirrored over the top (base facing away from the target, shoulder
        π - β2, elbow bent the other way): the local minima of this arm are mostly the base
        pinned at a limit while the target needs the over-the-top pose. ``iterations`` counts
        both runs. One target runs on floats (`_lm_scalar`), a batch on arrays; same steps.

        q0 is the start (shape (3,) or broadcastable to the batch). Without it the solver starts
        from the closed form for ``elbow`` (then the other elbow, then home) where that exists,
        which usually leaves nothing to iterate. It never raises for finite targets: an
        unreachable target returns converged=False with the closest pose found.
        """
        target = _finite_point3(p)
        start_q = None if q0 is None else _finite_point3(q0)
        if target is not None and (q0 is None or start_q is not None):
            return self._ik_numeric_scalar(
                target, start_q, _elbow_sign(elbow), tol_m, max_iterations, restart
            )
        p = _as_points(p, "p", allow_nonfinite=True)
        if not np.isfinite(p).all():
            raise ValueError(f"ik_numeric: target p must be finite, got {p.tolist()}")
        lead = p.shape[:-1]
        if p.ndim == 1 and q0 is None:
            seed = self._seed_scalar(p, _elbow_sign(elbow))
            err = math.dist(self._fk_scalar(*seed), p.tolist())
            if err <= tol_m:
                return IKResult(np.array(seed), True, 0, err)
            start = np.array([seed])
        else:
            flat = p.reshape(-1, 3)
            if q0 is None:
                start = self._seed_batch(flat, elbow)
            else:
                q0 = _as_points(q0, "q0")
                start = self.clip_to_limits(np.broadcast_to(q0, p.shape)).reshape(-1, 3)
        flat = p.reshape(-1, 3)
        q, converged, iterations, error = self._levenberg_marquardt(
            flat, start.copy(), tol_m, max_iterations
        )
        retry = np.flatnonzero(~converged) if restart else np.empty(0, dtype=int)
        if retry.size:
            q_r, conv_r, it_r, err_r = self._levenberg_marquardt(
                flat[retry],
                self._mirrored_start(start[retry], flat[retry]),
                tol_m,
                max_iterations,
            )
            iterations[retry] += it_r
            better = err_r < error[retry]
            take = retry[better]
            q[take], converged[take], error[take] = q_r[better], conv_r[better], err_r[better]
        if not lead:
            return IKResult(q[0], bool(converged[0]), int(iterations[0]), float(error[0]))
        return IKResult(
            q.reshape(p.shape),
            converged.reshape(lead),
            iterations.reshape(lead),
            error.reshape(lead),
        )

    def _ik_numeric_scalar(
        self,
        target: tuple[float, float, float],
        q0: tuple[float, float, float] | None,
        sign: float,
        tol_m: float,
        max_iterations: int,
        restart: bool,
    ) -> IKResult:
        """`ik_numeric` for one target on floats: the batch algorithm step for step, no numpy."""
        x, y, z = target
        if q0 is None:
            start = self._ik_scalar(x, y, z, sign) or self._ik_scalar(x, y, z, -sign)
            if start is None:
                start = tuple(self.home_rad.tolist())
            err = math.dist(self._fk_scalar(*start), target)
            if err <= tol_m:
                return IKResult(np.array(start), True, 0, err)
        else:
            (lo1, lo2, lo3), (up1, up2, up3) = self._lower, self._upper
            start = (
                min(max(q0[0], lo1), up1),
                min(max(q0[1], lo2), up2),
                min(max(q0[2], lo3), up3),
            )
        q, err, iterations = self._lm_scalar(target, start, tol_m, max_iterations)
        if err > tol_m and restart:
            q_r, err_r, it_r = self._lm_scalar(
                target, self._mirrored_scalar(start, x, y), tol_m, max_iterations
            )
            iterations += it_r
            if err_r < err:
                q, err = q_r, err_r
        return IKResult(np.array(q), err <= tol_m, iterations, err)

    def _mirrored_scalar(
        self, start: tuple[float, float, float], x: float, y: float
    ) -> tuple[float, float, float]:
        """`_mirrored_start` for one start pose."""
        (lo1, lo2, lo3), (up1, up2, up3) = self._lower, self._upper
        q1 = _wrap_scalar(math.atan2(y, x) + math.pi - self._off1, lo1)
        q2 = _wrap_scalar(math.pi - start[1] - 2.0 * self._off2, lo2)
        q3 = _wrap_scalar(-start[2] - 2.0 * self._off3, lo3)
        return (min(max(q1, lo1), up1), min(max(q2, lo2), up2), min(max(q3, lo3), up3))

    def _lm_scalar(
        self,
        target: tuple[float, float, float],
        q: tuple[float, float, float],
        tol_m: float,
        max_iterations: int,
    ) -> tuple[tuple[float, float, float], float, int]:
        """`_levenberg_marquardt` for one target: (q, error in m, iterations).

        The position Jacobian's columns give JᵀJ = [[u², 0, 0], [0, u² + v², u·u3 + v·v3],
        [0, u·u3 + v·v3, a3²]] (u, v: the tool's reach and height in the arm's plane; u3, v3:
        link 3's), so the damped step is the base joint's alone plus a 2×2 solve; a joint held
        at its limit has a zero column, i.e. no step, and the others solve without it.
        """
        tx, ty, tz = target
        (lo1, lo2, lo3), (up1, up2, up3) = self._lower, self._upper
        a2, a3, d1, sa = self.a2_m, self.a3_m, self.d1_m, self._s_alpha
        off1, off2, off3 = self._off1, self._off2, self._off3
        a3_sq = a3 * a3
        cos, sin = math.cos, math.sin
        tol_sq = tol_m * tol_m  # squared errors compare as the errors do, without a sqrt

        # The loop evaluates a candidate pose, keeps it if it is better, then steps. The start is
        # the first candidate: always kept (no error yet), which also takes μ from 1e-3 to 1e-4
        # and the count of steps from -1 to 0.
        n1, n2, n3 = q
        q1, q2, q3 = q
        err_sq = math.inf
        mu, grow = 1e-3, _MU_GROWTH
        iterations = -1
        min_improvement_sq = _MIN_IMPROVEMENT * _MIN_IMPROVEMENT
        while True:
            th1, b2 = n1 + off1, n2 + off2
            b3 = b2 + n3 + off3
            nc1, ns1 = cos(th1), sin(th1)
            nu3, nv3 = a3 * cos(b3), a3 * sin(b3)
            nu, nv = a2 * cos(b2) + nu3, a2 * sin(b2) + nv3
            fx, fy, fz = tx - nc1 * nu, ty - ns1 * nu, tz - (d1 + sa * nv)
            new_sq = fx * fx + fy * fy + fz * fz
            if new_sq < err_sq * min_improvement_sq:  # keep it; Jᵀe, JᵀJ change only with q
                q1, q2, q3, err_sq = n1, n2, n3, new_sq
                h = nc1 * fx + ns1 * fy
                g1 = nu * (nc1 * fy - ns1 * fx)
                g2 = sa * nu * fz - nv * h
                g3 = sa * nu3 * fz - nv3 * h
                uu = nu * nu
                uu_vv = uu + nv * nv
                m23 = nu * nu3 + nv * nv3
                mu *= 0.1
                if mu < 1e-12:
                    mu = 1e-12
                grow = _MU_GROWTH
            else:
                mu *= grow
                grow *= grow
            iterations += 1
            if err_sq <= tol_sq or mu >= 1e6 or iterations >= max_iterations:
                break
            d1_ = g1 / (uu + mu)
            if (q1 <= lo1 and d1_ < 0.0) or (q1 >= up1 and d1_ > 0.0):
                d1_ = 0.0
            m22, m33 = uu_vv + mu, a3_sq + mu
            det = m22 * m33 - m23 * m23
            d2 = (m33 * g2 - m23 * g3) / det
            d3 = (m22 * g3 - m23 * g2) / det
            hold2 = (q2 <= lo2 and d2 < 0.0) or (q2 >= up2 and d2 > 0.0)
            hold3 = (q3 <= lo3 and d3 < 0.0) or (q3 >= up3 and d3 > 0.0)
            if hold2 or hold3:  # solve again without the held joints' columns
                d2 = 0.0 if hold2 else g2 / m22
                d3 = 0.0 if hold3 else g3 / m33
            n1, n2, n3 = q1 + d1_, q2 + d2, q3 + d3
            if n1 < lo1:
                n1 = lo1
            elif n1 > up1:
                n1 = up1
            if n2 < lo2:
                n2 = lo2
            elif n2 > up2:
                n2 = up2
            if n3 < lo3:
                n3 = lo3
            elif n3 > up3:
                n3 = up3
        return (q1, q2, q3), math.sqrt(err_sq), iterations

    def _mirrored_start(self, start: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Restart poses: start's arm shape mirrored over the top, base facing away from target."""
        q = np.empty_like(start)
        q[:, 0] = np.arctan2(target[:, 1], target[:, 0]) + math.pi - self._off1
        q[:, 1] = math.pi - start[:, 1] - 2.0 * self._off2
        q[:, 2] = -start[:, 2] - 2.0 * self._off3
        return self.clip_to_limits(_wrap_into(q, self.lower_rad))

    def _seed_scalar(self, p: np.ndarray, sign: float) -> tuple[float, float, float]:
        x, y, z = p.tolist()
        for s in (sign, -sign):
            q = self._ik_scalar(x, y, z, s)
            if q is not None:
                return q
        return tuple(self.home_rad.tolist())

    def _seed_batch(self, flat: np.ndarray, elbow: Elbow) -> np.ndarray:
        sign = _elbow_sign(elbow)
        q, ok = self._ik_batch(flat, sign)
        if not ok.all():
            q_other, ok_other = self._ik_batch(flat, -sign)
            use = ~ok & ok_other
            q[use] = q_other[use]
            q[~ok & ~ok_other] = self.home_rad
        return q

    def _levenberg_marquardt(
        self, target: np.ndarray, q: np.ndarray, tol_m: float, max_iterations: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        e = target - self.fk(q)
        err = np.linalg.norm(e, axis=1)
        mu = np.full(err.shape, 1e-4)
        grow = np.full(err.shape, _MU_GROWTH)
        iterations = np.zeros(err.shape, dtype=int)
        active = err > tol_m
        eye = np.eye(3)
        lo, up = self.lower_rad, self.upper_rad
        for _ in range(max_iterations):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            qa, ea, mua = q[idx], e[idx], mu[idx, None, None]
            J = self.jacobian(qa)[:, :3, :]
            delta = _damped_step(J, ea, mua, eye)
            blocked = ((qa <= lo) & (delta < 0)) | ((qa >= up) & (delta > 0))
            if blocked.any():
                delta = _damped_step(J * ~blocked[:, None, :], ea, mua, eye)
            q_new = np.clip(qa + delta, lo, up)
            e_new = target[idx] - self.fk(q_new)
            err_new = np.linalg.norm(e_new, axis=1)
            better = err_new < err[idx] * _MIN_IMPROVEMENT
            keep = idx[better]
            q[keep], e[keep], err[keep] = q_new[better], e_new[better], err_new[better]
            mu[idx] = np.where(better, np.maximum(mu[idx] * 0.1, 1e-12), mu[idx] * grow[idx])
            grow[idx] = np.where(better, _MU_GROWTH, grow[idx] * grow[idx])
            iterations[idx] += 1
            active[idx] = (err[idx] > tol_m) & (mu[idx] < 1e6)
        return q, err <= tol_m, iterations, err

    # -- statics --------------------------------------------------------------------------------

    @staticmethod
    def _gravity_terms(robot: RobotDescription) -> tuple[float, ...]:
        """Mass-weighted lengths (kg·m) for the gravity torques: see `gravity_torques`."""
        _, j2, j3 = robot.joints
        m2, m3 = j2.link_mass_kg, j3.link_mass_kg
        c2x, c2y, _ = j2.link_com_m
        c3x, c3y, _ = j3.link_com_m
        return (
            m2 * (j2.a_m + c2x) + m3 * j2.a_m,  # × cos β2, on joint 2
            m2 * c2y,  # × -sin β2, on joint 2
            m3 * (j3.a_m + c3x),  # × cos β3, on joints 2 and 3
            m3 * c3y,  # × -sin β3, on joints 2 and 3
        )

    def gravity_torques(self, q: np.ndarray, payload_kg: float = 0.0) -> np.ndarray:
        """Joint torques in N·m, shape (..., 3), that hold the arm still against gravity.

        τ = ∂V/∂q for the potential V = g·Σ m·z of each link's mass at its centre of mass
        (joints[i].link_mass_kg at link_com_m in the link's DH frame i) plus a point payload of
        payload_kg at the tool. The base z axis is taken as vertical, so the base joint (a yaw)
        carries none. Positive torque turns the joint in its positive direction.
        """
        q = _as_points(q, "q")
        if payload_kg < 0 or not math.isfinite(payload_kg):
            raise ValueError(f"gravity_torques: payload_kg must be >= 0, got {payload_kg}")
        b2 = q[..., 1] + self._off2
        b3 = b2 + q[..., 2] + self._off3
        k2c, k2s, k3c, k3s = self._gravity
        k2c += payload_kg * self.a2_m
        k3c += payload_kg * self.a3_m
        g = self.robot.gravity_m_s2 * self._s_alpha
        t3 = g * (k3c * np.cos(b3) - k3s * np.sin(b3))
        out = np.zeros(q.shape)
        out[..., 1] = g * (k2c * np.cos(b2) - k2s * np.sin(b2)) + t3
        out[..., 2] = t3
        return out


def _damped_step(J: np.ndarray, e: np.ndarray, mu: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """Solve (JᵀJ + μI)·δ = Jᵀe for each row of a batch."""
    Jt = np.swapaxes(J, 1, 2)
    return np.linalg.solve(Jt @ J + mu * eye, (Jt @ e[:, :, None]))[:, :, 0]


def _elbow_sign(elbow: str) -> float:
    if elbow == "up":
        return 1.0
    if elbow == "down":
        return -1.0
    raise ValueError(f"elbow must be 'up' or 'down', got {elbow!r}")


def _as_points(values: np.ndarray, name: str, allow_nonfinite: bool = False) -> np.ndarray:
    """A float array whose last axis has length 3, else a ValueError naming the argument."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got shape {arr.shape}")
    if not allow_nonfinite and not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist() if arr.size < 10 else arr}")
    return arr


def _finite_point3(values: object) -> tuple[float, float, float] | None:
    """Three finite floats from a shape-(3,) float array or a list/tuple of three floats or ints;
    None for anything else, which then takes the general path (and its checks and errors)."""
    if type(values) is np.ndarray:
        if values.shape != (3,) or values.dtype.kind != "f":
            return None
        x, y, z = values.tolist()
    elif type(values) in (list, tuple) and len(values) == 3:
        x, y, z = values
        if not (type(x) in _SCALARS and type(y) in _SCALARS and type(z) in _SCALARS):
            return None
    else:
        return None
    total = x + y + z  # inf or nan unless all are finite (or the sum overflows: general path)
    if total - total != 0.0:
        return None
    return float(x), float(y), float(z)


_SCALARS = (float, int)
