"""Weighing a held object from joint torques (seed 2.2.8).

The load cells report the torque each motor holds. With a payload of mass m at the tool, the extra
static torque is tau = Jp(q)^T F with F = (0, 0, m g) the force the arm exerts upwards to hold it,
so F = Jp^-T tau, solved by least squares (Jp is the 3x3 position block of the geometric
Jacobian). The arm's own gravity is removed by a tare: torques measured at the same pose with the
gripper empty, subtracted before the solve.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import msgspec
import numpy as np

from arborist.kinematics import Arm


class WeighingError(ValueError):
    """The torques cannot give a mass: a singular pose, a bad tare or a bad class table."""


class Weight(msgspec.Struct, frozen=True):
    """A mass estimate: grams, the tool force it came from (N, base frame) and the class name."""

    mass_g: float
    force_n: np.ndarray
    weight_class: str | None
    residual_nm: float


def tool_force(
    arm: Arm, q: np.ndarray, torque_nm: np.ndarray, *, rcond: float = 1e-6
) -> np.ndarray:
    """The force (N, base frame) the tool exerts that explains joint torques tau = Jp^T F.

    Least squares on the position Jacobian; raises WeighingError where Jp is singular (the tool on
    the base axis or the arm stretched straight), because the vertical force is then unobservable.
    """
    q = np.asarray(q, dtype=float)
    torque_nm = np.asarray(torque_nm, dtype=float)
    if q.shape != (3,) or torque_nm.shape != (3,):
        raise WeighingError(
            f"expected 3 joint angles and 3 torques, got {q.shape} and {torque_nm.shape}"
        )
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(torque_nm))):
        raise WeighingError(f"non-finite input: q={q.tolist()} torque={torque_nm.tolist()}")
    jp = arm.jacobian(q)[:3, :]
    singular = np.linalg.svd(jp, compute_uv=False)
    if singular[-1] < 1e-3 * singular[0]:
        raise WeighingError(
            f"pose {np.degrees(q).round(1).tolist()} deg is near a singularity "
            f"(Jacobian condition {singular[0] / max(singular[-1], 1e-300):.0f}); weigh elsewhere"
        )
    force, *_ = np.linalg.lstsq(jp.T, torque_nm, rcond=rcond)
    return force


def classify(mass_g: float, classes: Mapping[str, tuple[float, float]]) -> str | None:
    """The name of the class whose [low, high) range in grams holds mass_g, or None."""
    for name, (low, high) in classes.items():
        if low <= mass_g < high:
            return name
    return None


def check_classes(classes: Mapping[str, tuple[float, float]]) -> None:
    """Raise WeighingError unless the class ranges are well-formed and do not overlap."""
    spans = []
    for name, span in classes.items():
        if len(span) != 2:
            raise WeighingError(f"weight class '{name}': expected [low_g, high_g], got {span!r}")
        low, high = float(span[0]), float(span[1])
        if not (math.isfinite(low) and low < high):
            raise WeighingError(f"weight class '{name}': need low < high, got [{low}, {high}]")
        spans.append((low, high, name))
    spans.sort()
    for (_, high_a, name_a), (low_b, _, name_b) in itertools.pairwise(spans):
        if low_b < high_a:
            raise WeighingError(f"weight classes '{name_a}' and '{name_b}' overlap")


def estimate_mass(
    arm: Arm,
    q: np.ndarray,
    torque_nm: np.ndarray,
    tare_nm: np.ndarray,
    *,
    gravity_m_s2: float | None = None,
    classes: Mapping[str, tuple[float, float]] | None = None,
) -> Weight:
    """Estimate the held mass (g) from loaded torques and a tare at the same pose (both N·m)."""
    g = arm.robot.gravity_m_s2 if gravity_m_s2 is None else gravity_m_s2
    if g <= 0:
        raise WeighingError(f"gravity must be > 0 m/s² to weigh, got {g}")
    extra = np.asarray(torque_nm, dtype=float) - np.asarray(tare_nm, dtype=float)
    force = tool_force(arm, q, extra)
    jp = arm.jacobian(np.asarray(q, dtype=float))[:3, :]
    # Only a vertical force is expected; the residual says how well that model explains tau.
    vertical = np.array([0.0, 0.0, force[2]])
    residual = float(np.linalg.norm(jp.T @ vertical - extra))
    mass_g = force[2] / g * 1000.0
    weight_class = classify(mass_g, classes) if classes else None
    return Weight(
        mass_g=float(mass_g), force_n=force, weight_class=weight_class, residual_nm=residual
    )
