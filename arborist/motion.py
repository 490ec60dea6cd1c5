"""Trajectories for the arm: cubic, quintic, trapezoidal, via-point paths, joint or task space.

Every trajectory has ``duration`` (s) and ``sample(t)`` -> (position, velocity, acceleration).
For a scalar t each is shape (n,); for an array of times, shape t.shape + (n,). Times outside
[0, duration] are clamped to it, so before the start a trajectory reports its start state and after
the end its end state (including any non-zero boundary velocity it was given). Positions are joint
angles in rad (velocities rad/s, accelerations rad/s²) for joint-space trajectories and tool
positions in m for the Cartesian paths that `TaskSpaceTrajectory` maps through inverse kinematics.

`min_duration` and `fastest` find the shortest rest-to-rest duration that keeps every joint within
its velocity and acceleration limits, with all joints arriving together.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Literal

import numpy as np

from arborist.kinematics import Arm, UnreachableError
from arborist.robot import RobotDescription

__all__ = [
    "PolynomialTrajectory",
    "TaskSpaceTrajectory",
    "Trajectory",
    "TrapezoidalTrajectory",
    "ViaPointPath",
    "cubic",
    "fastest",
    "min_duration",
    "quintic",
    "trapezoid",
]

Profile = Literal["cubic", "quintic", "trapezoid"]
Sample = tuple[np.ndarray, np.ndarray, np.ndarray]

# Peak |velocity| and |acceleration| of a rest-to-rest move of distance D over time T are
# k_v·D/T and k_a·D/T² for the polynomial profiles.
_PEAK_FACTORS = {
    "cubic": (1.5, 6.0),
    "quintic": (15.0 / 8.0, 10.0 / math.sqrt(3.0)),
}


class Trajectory(ABC):
    """A motion from t = 0 to t = duration (s), sampled for position, velocity, acceleration."""

    duration: float

    def sample(self, t: float | np.ndarray) -> Sample:
        """(position, velocity, acceleration) at time(s) t in s, clamped to [0, duration]."""
        times = np.asarray(t, dtype=float)
        if not np.isfinite(times).all():
            raise ValueError(f"sample times must be finite, got {t!r}")
        clamped = np.clip(times, 0.0, self.duration).reshape(-1)
        pos, vel, acc = self._evaluate(clamped)
        shape = (*times.shape, pos.shape[-1])
        return pos.reshape(shape), vel.reshape(shape), acc.reshape(shape)

    @property
    def start(self) -> np.ndarray:
        """Position at t = 0."""
        return self.sample(0.0)[0]

    @property
    def end(self) -> np.ndarray:
        """Position at t = duration."""
        return self.sample(self.duration)[0]

    @abstractmethod
    def _evaluate(self, t: np.ndarray) -> Sample:
        """Position, velocity, acceleration, each (m, n), at times t (m,) within [0, duration]."""


def _vector(value: object, name: str, n: int | None = None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (n is not None and arr.shape[0] != n):
        want = f"({n},)" if n is not None else "(n,)"
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _duration(value: float, name: str = "duration") -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number of seconds, got {value}")
    return value


class PolynomialTrajectory(Trajectory):
    """One polynomial in t per coordinate: position = Σ coeffs[:, k]·t^k for t in [0, duration]."""

    def __init__(self, coeffs: np.ndarray, duration: float):
        self.coeffs = np.asarray(coeffs, dtype=float)
        self.duration = _duration(duration)
        k = self.coeffs.shape[1]
        powers = np.arange(k)
        self._d1 = self.coeffs[:, 1:] * powers[1:]
        self._d2 = self._d1[:, 1:] * powers[1:-1] if k > 2 else np.zeros((len(self.coeffs), 1))

    @classmethod
    def fit(
        cls, duration: float, start: list[np.ndarray], end: list[np.ndarray]
    ) -> PolynomialTrajectory:
        """The polynomial of degree 2·len(start) - 1 matching the derivatives start and end.

        ``start`` and ``end`` hold (position, velocity[, acceleration]) at t = 0 and t = duration:
        the seed's boundary equations (section 2.2.5), solved as one linear system.
        """
        T = _duration(duration)
        order = len(start)
        k = 2 * order
        M = np.zeros((k, k))
        for row, t in ((0, 0.0), (order, T)):
            for deriv in range(order):
                for power in range(deriv, k):
                    factor = math.perm(power, deriv)
                    M[row + deriv, power] = factor * t ** (power - deriv)
        rhs = np.stack([*start, *end])
        return cls(np.linalg.solve(M, rhs).T, T)

    def _evaluate(self, t: np.ndarray) -> Sample:
        return (
            np.polynomial.polynomial.polyval(t, self.coeffs.T).T,
            np.polynomial.polynomial.polyval(t, self._d1.T).T,
            np.polynomial.polynomial.polyval(t, self._d2.T).T,
        )


def cubic(
    q0: np.ndarray,
    qf: np.ndarray,
    duration: float,
    v0: np.ndarray | None = None,
    vf: np.ndarray | None = None,
) -> PolynomialTrajectory:
    """Cubic from q0 to qf in duration s with boundary velocities v0, vf (default rest)."""
    q0 = _vector(q0, "q0")
    n = len(q0)
    qf = _vector(qf, "qf", n)
    v0 = np.zeros(n) if v0 is None else _vector(v0, "v0", n)
    vf = np.zeros(n) if vf is None else _vector(vf, "vf", n)
    return PolynomialTrajectory.fit(duration, [q0, v0], [qf, vf])


def quintic(
    q0: np.ndarray,
    qf: np.ndarray,
    duration: float,
    v0: np.ndarray | None = None,
    vf: np.ndarray | None = None,
    a0: np.ndarray | None = None,
    af: np.ndarray | None = None,
) -> PolynomialTrajectory:
    """Quintic from q0 to qf in duration s with boundary velocities and accelerations."""
    q0 = _vector(q0, "q0")
    n = len(q0)
    qf = _vector(qf, "qf", n)
    given = [v0, vf, a0, af]
    v0, vf, a0, af = (
        np.zeros(n) if x is None else _vector(x, name, n)
        for x, name in zip(given, ("v0", "vf", "a0", "af"), strict=True)
    )
    return PolynomialTrajectory.fit(duration, [q0, v0, a0], [qf, vf, af])


class TrapezoidalTrajectory(Trajectory):
    """Rest-to-rest moves with constant acceleration, cruise, constant deceleration per joint.

    Every joint uses its acceleration limit and the lowest cruise speed that arrives at
    ``duration``, so all joints start and stop together. Raises ValueError if a joint cannot
    make its move in ``duration`` within its limits.
    """

    def __init__(
        self,
        q0: np.ndarray,
        qf: np.ndarray,
        max_velocity: np.ndarray,
        max_accel: np.ndarray,
        duration: float | None = None,
    ):
        self.q0 = _vector(q0, "q0")
        n = len(self.q0)
        self.qf = _vector(qf, "qf", n)
        v_max = _positive(max_velocity, "max_velocity", n)
        a_max = _positive(max_accel, "max_accel", n)
        fastest_t = min_duration(self.q0, self.qf, v_max, a_max, "trapezoid")
        if duration is None:
            duration = fastest_t if fastest_t > 0 else 1e-9
        self.duration = _duration(duration)
        if self.duration < fastest_t * (1 - 1e-12):
            raise ValueError(
                f"trapezoid: duration {self.duration:.4g} s is shorter than the fastest move "
                f"within the limits, {fastest_t:.4g} s"
            )
        delta = self.qf - self.q0
        dist = np.abs(delta)
        T = self.duration
        disc = np.maximum(a_max * a_max * T * T - 4.0 * a_max * dist, 0.0)
        self.cruise_velocity = (a_max * T - np.sqrt(disc)) / 2.0  # per joint, rad/s (>= 0)
        self.accel = a_max
        self.accel_time = self.cruise_velocity / a_max
        self._sign = np.sign(delta)

    def _evaluate(self, t: np.ndarray) -> Sample:
        t = t[:, None]
        T, a, v, ta, s = (
            self.duration,
            self.accel,
            self.cruise_velocity,
            self.accel_time,
            self._sign,
        )
        rising = t < ta
        falling = t > T - ta
        left = T - t
        dist = np.where(
            rising,
            0.5 * a * t * t,
            np.where(
                falling, np.abs(self.qf - self.q0) - 0.5 * a * left * left, v * t - 0.5 * v * ta
            ),
        )
        speed = np.where(rising, a * t, np.where(falling, a * left, v))
        accel = np.where(rising, a, np.where(falling, -a, 0.0))
        return self.q0 + s * dist, s * speed, s * accel


def trapezoid(
    q0: np.ndarray,
    qf: np.ndarray,
    max_velocity: np.ndarray,
    max_accel: np.ndarray,
    duration: float | None = None,
) -> TrapezoidalTrajectory:
    """A synchronised trapezoidal move, fastest within the limits unless a duration is given."""
    return TrapezoidalTrajectory(q0, qf, max_velocity, max_accel, duration)


def _positive(value: object, name: str, n: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ValueError(f"{name} must be positive and finite, got {arr.tolist()}")
    return arr


def min_duration(
    q0: np.ndarray,
    qf: np.ndarray,
    max_velocity: np.ndarray,
    max_accel: np.ndarray,
    profile: Profile = "quintic",
) -> float:
    """Shortest duration in s of a rest-to-rest move q0 -> qf within per-joint limits.

    max_velocity (rad/s) and max_accel (rad/s²) are per joint (or one value for all). The result
    is the slowest joint's minimum, so a synchronised move of this duration keeps every joint
    within its limits and at least one joint exactly at a limit. 0 if q0 == qf.
    """
    q0 = _vector(q0, "q0")
    n = len(q0)
    dist = np.abs(_vector(qf, "qf", n) - q0)
    v_max = _positive(max_velocity, "max_velocity", n)
    a_max = _positive(max_accel, "max_accel", n)
    if profile == "trapezoid":
        reaches_cruise = dist >= v_max * v_max / a_max
        per_joint = np.where(
            reaches_cruise, dist / v_max + v_max / a_max, 2.0 * np.sqrt(dist / a_max)
        )
    elif profile in _PEAK_FACTORS:
        k_v, k_a = _PEAK_FACTORS[profile]
        per_joint = np.maximum(k_v * dist / v_max, np.sqrt(k_a * dist / a_max))
    else:
        raise ValueError(f"profile must be 'cubic', 'quintic' or 'trapezoid', got {profile!r}")
    return float(per_joint.max())


def fastest(
    q0: np.ndarray, qf: np.ndarray, robot: RobotDescription, profile: Profile = "quintic"
) -> Trajectory:
    """The fastest rest-to-rest joint move of a profile within the robot's velocity/accel limits."""
    v_max, a_max = robot.max_velocity_rad_s, robot.max_accel_rad_s2
    if profile == "trapezoid":
        return TrapezoidalTrajectory(q0, qf, v_max, a_max)
    T = min_duration(q0, qf, v_max, a_max, profile)
    T = T if T > 0 else 1e-9  # no motion: a valid, instantaneous trajectory
    return cubic(q0, qf, T) if profile == "cubic" else quintic(q0, qf, T)


class ViaPointPath(Trajectory):
    """A path through via points at given times, one cubic or quintic segment between each pair.

    Velocities at interior via points follow the usual heuristic (Craig, ch. 7): zero where the
    direction of motion reverses, else the mean of the two neighbouring segment slopes; the path
    starts and ends at rest. Quintic segments also take zero acceleration at every via point.
    Position and velocity (and for quintic acceleration) are continuous at the via points.
    """

    def __init__(
        self, points: np.ndarray, times: np.ndarray, kind: Literal["cubic", "quintic"] = "cubic"
    ):
        points = np.asarray(points, dtype=float)
        times = np.asarray(times, dtype=float)
        if points.ndim != 2 or len(points) < 2:
            raise ValueError(f"points must have shape (k >= 2, n), got shape {points.shape}")
        if times.shape != (len(points),):
            raise ValueError(f"times must have shape ({len(points)},), got shape {times.shape}")
        if not (np.isfinite(points).all() and np.isfinite(times).all()):
            raise ValueError("points and times must be finite")
        if times[0] != 0.0 or not (np.diff(times) > 0).all():
            raise ValueError(f"times must start at 0 and strictly increase, got {times.tolist()}")
        if kind not in ("cubic", "quintic"):
            raise ValueError(f"kind must be 'cubic' or 'quintic', got {kind!r}")
        self.points, self.times, self.kind = points, times, kind
        self.duration = float(times[-1])
        self.velocities = _via_velocities(points, times)
        make = cubic if kind == "cubic" else quintic
        self.segments = [
            make(
                points[i],
                points[i + 1],
                times[i + 1] - times[i],
                self.velocities[i],
                self.velocities[i + 1],
            )
            for i in range(len(points) - 1)
        ]

    def _evaluate(self, t: np.ndarray) -> Sample:
        which = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.segments) - 1)
        n = self.points.shape[1]
        out = [np.empty((len(t), n)) for _ in range(3)]
        for i in np.unique(which):  # a loop over segments, not points
            rows = which == i
            for dest, part in zip(
                out, self.segments[i]._evaluate(t[rows] - self.times[i]), strict=True
            ):
                dest[rows] = part
        return out[0], out[1], out[2]


def _via_velocities(points: np.ndarray, times: np.ndarray) -> np.ndarray:
    slopes = np.diff(points, axis=0) / np.diff(times)[:, None]
    v = np.zeros_like(points)
    before, after = slopes[:-1], slopes[1:]
    v[1:-1] = np.where(np.sign(before) == np.sign(after), 0.5 * (before + after), 0.0)
    return v


class TaskSpaceTrajectory(Trajectory):
    """A Cartesian tool path mapped to joint space through the arm's closed-form IK.

    ``path`` is any trajectory over tool positions in m (for instance ``cubic(p0, pf, T)`` or a
    `ViaPointPath`). ``sample(t)`` returns joint angles (rad), rates (rad/s) and accelerations
    (rad/s²): q = ik(p), qd = J⁻¹·v, qdd = J⁻¹·(a - J̇·qd), vectorised over the times (inverse
    with the damping of `Arm.joint_velocity`). ``sample_tool(t)`` returns the Cartesian path.
    The path is checked at construction on ``check_samples`` evenly spaced times; if any is out
    of reach or limits `UnreachableError` names the first failing times.
    """

    def __init__(
        self,
        arm: Arm,
        path: Trajectory,
        elbow: Literal["up", "down"] = "up",
        check_samples: int = 201,
    ):
        self.arm, self.path, self.elbow = arm, path, elbow
        self.duration = path.duration
        times = np.linspace(0.0, self.duration, check_samples)
        _, ok = arm.ik(path.sample(times)[0], elbow, return_mask=True)
        if not ok.all():
            bad = times[~ok]
            try:
                arm.ik(path.sample(bad)[0], elbow)
                reasons = ["unreachable"] * len(bad)  # pragma: no cover - the mask said it fails
            except UnreachableError as error:
                reasons = [
                    f"t = {t:.3f} s: {why}" for t, why in zip(bad, error.reasons, strict=True)
                ]
            shown = ", ".join(f"{x:.3f}" for x in bad[:5])
            raise UnreachableError(
                f"task-space path leaves the workspace at {len(bad)} of {check_samples} "
                f"checked times (t = {shown} s); first: {reasons[0]}",
                ~ok,
                [(int(i),) for i in np.flatnonzero(~ok)],
                reasons,
            )

    def sample_tool(self, t: float | np.ndarray) -> Sample:
        """Tool position (m), velocity (m/s) and acceleration (m/s²) along the Cartesian path."""
        return self.path.sample(t)

    def _evaluate(self, t: np.ndarray) -> Sample:
        p, v, a = self.path._evaluate(t)
        q = self.arm.ik(p, self.elbow)
        qd = self.arm.joint_velocity(q, v)
        qdd = self.arm.joint_acceleration(q, qd, a)
        return q, qd, qdd
