"""The run context every node reaches through `self.context`.

It holds the robot (an arborist.drivers Robot), the robot description, the arm (kinematics,
made on first use), the mission, the seed, the run report, plugin section values and the
resources section builders made (e.g. the world).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import msgspec

from arborist.behaviours.resources import ResourceOwners
from arborist.mission.report import RunReport

if TYPE_CHECKING:
    from arborist.mission.load import Mission
    from arborist.robot import RobotDescription


class Context(msgspec.Struct):
    """What a node can reach. `robot` is None when a tree is built only to be shown.

    `view` is the run's live view (an arborist.view.LiveView) or None (`arborist run
    --no-view`, library runs, tests). Its publish_* methods never block; skills publish what
    helps a watcher (detections, the planned tool path) only when it is not None.
    """

    mission: Mission
    description: RobotDescription | None
    report: RunReport
    robot: Any = None
    seed: int = 0
    sections: dict[str, Any] = msgspec.field(default_factory=dict)
    resources: dict[str, Any] = msgspec.field(default_factory=dict)
    view: Any = None
    tick_hooks: list[Callable[[], None]] = msgspec.field(default_factory=list)
    """Called before every tree tick (e.g. a simulated world catching up with the robot)."""
    closers: list[Callable[[], None]] = msgspec.field(default_factory=list)
    """Called when the run stops (e.g. a camera's capture thread), after the nodes are halted."""
    owners: ResourceOwners = msgspec.field(default_factory=ResourceOwners)
    """Which node holds which resource (arm, gripper, ...) right now."""
    _arm: Any = None

    def now(self) -> float:
        """Robot time, s (simulated on the sim, wall clock on the board)."""
        if self.robot is None:
            raise RuntimeError("no robot connected: this tree was built without a device")
        return float(self.robot.now())

    @property
    def arm(self) -> Any:
        """The arm's kinematics (arborist.kinematics.Arm) for the mission's robot description."""
        if self._arm is None:
            from arborist.kinematics import Arm

            path = self.mission.robot_path
            self._arm = Arm.from_yaml(path) if path is not None else Arm.default()
        return self._arm

    def resource(self, name: str) -> Any:
        """A resource made by a section builder; KeyError lists what exists."""
        try:
            return self.resources[name]
        except KeyError:
            have = ", ".join(sorted(self.resources)) or "none"
            raise KeyError(f"no resource '{name}' on the run context (have: {have})") from None

    def log(self, message: str, *, level: str = "info", node: str | None = None) -> None:
        """Record a message in the run report's log, stamped with robot time."""
        fields: dict[str, Any] = {"level": level}
        if node is not None:
            fields["node"] = node
        self.report.note(message, **fields)
