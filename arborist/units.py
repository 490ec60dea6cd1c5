"""Unit conversions at the driver edge, in one place: ticks <-> rad, load-cell counts <-> N·m.

Everything inside arborist is SI. The wire carries joint angles in encoder ticks from home, speeds
in ticks/s and joint torques as raw load-cell ADC counts; the robot description gives the encoder
resolution and each joint's load-cell calibration, torque_nm = (counts - offset) * scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arborist.robot import RobotDescription


@dataclass(frozen=True)
class JointUnits:
    """Per-joint conversion factors taken from a robot description."""

    rad_per_tick: float
    offset_counts: np.ndarray
    scale_nm_per_count: np.ndarray

    @classmethod
    def from_robot(cls, robot: RobotDescription) -> JointUnits:
        """The conversions for `robot` (encoder resolution and load-cell calibration)."""
        offset = np.array([j.load_cell.offset_counts for j in robot.joints], dtype=float)
        scale = np.array([j.load_cell.scale_nm_per_count for j in robot.joints], dtype=float)
        offset.setflags(write=False)
        scale.setflags(write=False)
        return cls(robot.rad_per_tick, offset, scale)

    def ticks_to_rad(self, ticks: np.ndarray) -> np.ndarray:
        """Joint angles (or speeds, ticks/s -> rad/s) from encoder ticks."""
        return np.asarray(ticks, dtype=float) * self.rad_per_tick

    def rad_to_ticks(self, rad: np.ndarray) -> np.ndarray:
        """Encoder ticks (float, as the wire carries them) from joint angles in rad (or rad/s)."""
        return np.asarray(rad, dtype=float) / self.rad_per_tick

    def counts_to_nm(self, counts: np.ndarray) -> np.ndarray:
        """Joint torques in N·m from raw load-cell counts, one per joint."""
        return (np.asarray(counts, dtype=float) - self.offset_counts) * self.scale_nm_per_count

    def nm_to_counts(self, torque_nm: np.ndarray) -> np.ndarray:
        """Raw load-cell counts a joint torque in N·m reads as (what a load cell would report)."""
        return np.asarray(torque_nm, dtype=float) / self.scale_nm_per_count + self.offset_counts
