"""Load-cell calibration: each joint's offset and scale from known masses at the tool.

The teams' procedure (seed 2.2.8): zero at a known pose, then hang known masses at the tool.
A joint's raw reading is c = offset + τ / scale, with τ the static torque the joint holds:
the links' gravity plus τ = Jᵀ F for the payload's force F = (0, 0, m g) (arborist.kinematics,
`Arm.gravity_torques`). With readings at two or more masses, offset and 1/scale are fitted per
joint by least squares; their uncertainty comes from the readings' noise. A joint whose torque
does not change with the mass (the base: a vertical axis) keeps its scale and gets its offset.

`mass_resolution` turns the fitted scales and the noise floor into what weighing can tell apart
with a given averaging: the 1-sigma mass error at the weighing pose and the hysteresis seen when
the mass comes off again.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from arborist.drivers.base import Robot
from arborist.kinematics import Arm

MIN_TORQUE_SPAN_NM = 1e-3
"""A joint whose holding torque changes less than this across the masses cannot be scaled."""


SLOPE_SIGMAS = 5.0
"""A fitted counts-per-N·m slope must exceed this many of its own sigmas to count as felt."""


class LoadCellCalibrationError(ValueError):
    """The readings cannot calibrate the load cells (bad masses, a reversed or dead cell)."""


@dataclass(frozen=True)
class Reading:
    """Raw load-cell counts averaged at one pose and payload: mean and standard deviation per
    status reply (each reply already averages load_cell_samples ADC samples), and how many."""

    mass_kg: float
    q_rad: np.ndarray
    mean_counts: np.ndarray
    std_counts: np.ndarray
    replies: int


@dataclass(frozen=True)
class JointFit:
    """One joint's calibration: offset (counts) and scale (N·m per count) with their 1-sigma
    uncertainty; noise_counts is the per-ADC-sample noise (the description's noise_counts);
    scaled is False when the masses did not load this joint (scale kept from the description)."""

    offset_counts: float
    offset_sigma_counts: float
    scale_nm_per_count: float
    scale_sigma_nm_per_count: float
    noise_counts: float
    scaled: bool


def read_counts(robot: Robot, mass_kg: float, duration_s: float) -> Reading:
    """Average the raw load-cell counts over `duration_s` of robot time (the arm still)."""
    counts, angles = [], []
    end = robot.now() + duration_s
    while True:
        status = robot.status()
        counts.append(robot.units.nm_to_counts(status.torque))
        angles.append(np.asarray(status.q, dtype=float))
        if robot.now() >= end:
            break
        robot.sleep(0.01)
    stack = np.array(counts)
    return Reading(
        mass_kg=float(mass_kg),
        q_rad=np.mean(angles, axis=0),
        mean_counts=stack.mean(axis=0),
        std_counts=stack.std(axis=0, ddof=1) if len(stack) > 1 else np.zeros(3),
        replies=len(stack),
    )


def check_masses(masses_kg: list[float]) -> None:
    """LoadCellCalibrationError unless there is at least one mass and each is > 0 and finite."""
    if not masses_kg:
        raise LoadCellCalibrationError("give at least one known mass (--mass-kg 0.25)")
    for mass in masses_kg:
        if not (math.isfinite(mass) and mass > 0):
            raise LoadCellCalibrationError(
                f"a calibration mass must be a known weight > 0 kg, got {mass:g} kg "
                "(the zero reading is taken without one)"
            )


def check_slope(name: str, joint: int, counts_per_nm: float, sigma_counts_per_nm: float) -> None:
    """LoadCellCalibrationError unless the fitted slope is positive beyond its noise.

    A slope within SLOPE_SIGMAS of zero is a cell that does not feel the load (a dead or
    unplugged cell reads the same with and without the mass, and rounding alone then decides
    the slope's sign); one clearly below zero is a cell wired or mounted reversed.
    """
    bound = SLOPE_SIGMAS * sigma_counts_per_nm
    where = f"joint {joint} '{name}'"
    if counts_per_nm < -bound:
        raise LoadCellCalibrationError(
            f"{where}: its reading fell as the load rose ({counts_per_nm:.3g} ± "
            f"{sigma_counts_per_nm:.2g} counts per N·m): the load cell is wired or mounted reversed"
        )
    if not counts_per_nm > bound:
        raise LoadCellCalibrationError(
            f"{where}: its reading did not follow the load ({counts_per_nm:.3g} ± "
            f"{sigma_counts_per_nm:.2g} counts per N·m, within the noise): the load cell does not "
            "feel the load (unplugged, dead, or not in the joint's load path)"
        )


def fit_joints(
    arm: Arm, readings: list[Reading], samples_per_reply: int, default_scale: np.ndarray
) -> list[JointFit]:
    """Fit c = offset + τ(q, m) / scale per joint over the readings (see the module docstring)."""
    if len({r.mass_kg for r in readings}) < 2:
        raise LoadCellCalibrationError("need readings at two different masses (zero and one)")
    torque = np.array([arm.gravity_torques(r.q_rad, r.mass_kg).reshape(3) for r in readings])
    counts = np.array([r.mean_counts for r in readings])
    sigma_mean = np.array([r.std_counts / math.sqrt(max(r.replies, 1)) for r in readings])
    noise_per_sample = np.mean([r.std_counts for r in readings], axis=0) * math.sqrt(
        samples_per_reply
    )
    fits = []
    for j in range(3):
        sigma = max(float(np.sqrt(np.mean(sigma_mean[:, j] ** 2))), 1e-9)
        tau = torque[:, j]
        if np.ptp(tau) < MIN_TORQUE_SPAN_NM:
            scale = float(default_scale[j])
            offsets = counts[:, j] - tau / scale
            fits.append(
                JointFit(
                    float(offsets.mean()), sigma / math.sqrt(len(readings)), scale, 0.0,
                    float(noise_per_sample[j]), scaled=False,
                )
            )  # fmt: skip
            continue
        design = np.column_stack((np.ones_like(tau), tau))
        (offset, inverse_scale), *_ = np.linalg.lstsq(design, counts[:, j], rcond=None)
        covariance = sigma**2 * np.linalg.inv(design.T @ design)
        check_slope(arm.robot.joints[j].name, j, inverse_scale, math.sqrt(covariance[1, 1]))
        scale = 1.0 / inverse_scale
        fits.append(
            JointFit(
                float(offset), float(math.sqrt(covariance[0, 0])), float(scale),
                float(math.sqrt(covariance[1, 1]) * scale**2), float(noise_per_sample[j]), True,
            )
        )  # fmt: skip
    return fits


@dataclass(frozen=True)
class Resolution:
    """What weighing can tell apart: the 1-sigma mass error (g) of one weighing with `replies`
    status replies averaged (tare and load), the hysteresis seen as mass (g), and per weight
    class whether it is wider than twice the resolution (3 sigma + hysteresis)."""

    sigma_g: float
    hysteresis_g: float
    replies: int
    resolution_g: float
    classes: dict[str, bool]

    @property
    def separable(self) -> bool:
        """Whether every class can be told from its neighbours."""
        return all(self.classes.values())


def mass_resolution(
    arm: Arm,
    q_rad: np.ndarray,
    fits: list[JointFit],
    samples_per_reply: int,
    replies: int,
    hysteresis_counts: np.ndarray,
    classes: Mapping[str, tuple[float, float]] | None = None,
) -> Resolution:
    """The weighing resolution at pose `q_rad` (see `Resolution`)."""
    jp = arm.jacobian(np.asarray(q_rad, dtype=float))[:3, :]
    row = np.linalg.pinv(jp.T)[2]  # F_z from the joint torques
    scale = np.array([f.scale_nm_per_count for f in fits])
    sigma_nm = np.array([f.noise_counts for f in fits]) / math.sqrt(samples_per_reply) * scale
    # A weighing subtracts a tare: both averaged over `replies` replies.
    sigma_fz = math.sqrt(float(np.sum((row * sigma_nm) ** 2)) * 2.0 / max(replies, 1))
    g = arm.robot.gravity_m_s2
    sigma_g = sigma_fz / g * 1000.0
    hysteresis_g = abs(float(row @ (np.asarray(hysteresis_counts) * scale))) / g * 1000.0
    resolution = 3.0 * sigma_g + hysteresis_g
    verdict = {
        name: (high - low) > 2.0 * resolution for name, (low, high) in (classes or {}).items()
    }
    return Resolution(sigma_g, hysteresis_g, replies, resolution, verdict)
