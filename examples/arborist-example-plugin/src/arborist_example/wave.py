"""`wave`: swing one joint back and forth about the present pose, then return to it.

A small but complete node: declared, range-checked parameters; motion started without blocking
and checked each tick in robot time; a failure that says which joint stalled and by how much.
"""

from __future__ import annotations

import numpy as np
from arborist.behaviours import Node, Param, Status


class Wave(Node):
    """Wave joint `joint` `times` times by +-amplitude_rad about the present pose, then return.

    Each swing must arrive within tolerance_rad in swing_limit_s of robot time, else the node
    fails naming the joint and how far it was from the target.
    """

    type_name = "wave"
    resources = ("arm",)  # it commands the arm: held while it runs, stopped if it is halted
    joint = Param(int, 0, minimum=0, maximum=2, doc="joint that waves: 0 base, 1 shoulder, 2 elbow")
    times = Param(int, 2, minimum=1, maximum=20, doc="how many waves (two swings each)")
    amplitude_rad = Param(float, 0.3, unit="rad", minimum=0.01, maximum=2.0, doc="swing size")
    tolerance_rad = Param(float, 0.01, unit="rad", minimum=1e-4, doc="close enough to arrive")
    swing_limit_s = Param(float, 2.0, unit="s", minimum=0.05, doc="longest one swing may take")

    def initialise(self) -> None:
        robot = self.context.robot
        centre = np.array(robot.status().q, dtype=float)  # rad
        self.targets: list[np.ndarray] = []
        for _ in range(self.times):
            for sign in (1.0, -1.0):
                target = centre.copy()
                target[self.joint] += sign * self.amplitude_rad
                self.targets.append(target)
        self.targets.append(centre)
        self.index = 0
        self.problem = self._out_of_limits()
        if not self.problem:
            self._start_swing()

    def _out_of_limits(self) -> str:
        joint = self.context.description.joints[self.joint]
        for target in self.targets:
            value = float(target[self.joint])
            if not joint.lower_rad <= value <= joint.upper_rad:
                return (
                    f"joint {self.joint} ({joint.name}) would reach {value:.3f} rad, outside "
                    f"its limits {joint.lower_rad:.3f}..{joint.upper_rad:.3f} rad"
                )
        return ""

    def _start_swing(self) -> None:
        self.context.robot.move_joints(self.targets[self.index])
        self.swing_started_s = self.context.now()

    def update(self) -> Status:
        if self.problem:
            self.feedback_message = self.problem
            return Status.FAILURE
        q = self.context.robot.status().q  # rad
        error_rad = abs(float(q[self.joint] - self.targets[self.index][self.joint]))
        if error_rad <= self.tolerance_rad:
            self.index += 1
            if self.index == len(self.targets):
                plural = "s" if self.times != 1 else ""
                self.feedback_message = f"waved {self.times} time{plural}"
                self.context.log(self.feedback_message, node=self.name)
                return Status.SUCCESS
            self._start_swing()
        elif self.context.now() - self.swing_started_s > self.swing_limit_s:
            self.feedback_message = (
                f"joint {self.joint} stalled {error_rad:.3f} rad from swing {self.index + 1}'s "
                f"target after {self.swing_limit_s:g} s"
            )
            return Status.FAILURE
        self.feedback_message = f"swing {self.index + 1} of {len(self.targets)}"
        return Status.RUNNING
