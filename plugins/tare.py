"""`tare`: the load-cell torques at the weighing pose with the gripper empty, for `weigh`."""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Output, Status
from arborist.plugins.load_cell import PoseMeasurement


class Tare(PoseMeasurement):
    """Move to the weighing pose empty and record the arm's own torques (N·m) as the tare.

    `weigh` subtracts it at the same pose, which removes the arm's own gravity (seed 2.2.8).
    """

    type_name = "tare"
    tare = Output(dict, key="tare", doc="{pose_rad, q_rad, torque_nm} at the weighing pose")

    def measured(self, q_rad: np.ndarray, torque_nm: np.ndarray) -> Status:
        self.tare = {
            "pose_rad": self.pose_rad.tolist(),
            "q_rad": q_rad.tolist(),
            "torque_nm": torque_nm.tolist(),
        }
        self.feedback_message = f"tare {np.round(torque_nm, 4).tolist()} N·m"
        return Status.SUCCESS
