"""A Context for testing one node on its own, without a mission file or a tree.

    with connect_homed("sim") as robot:  # arborist.drivers.homing: a fresh arm, homed
        node = ApproachAbove(params={"height_m": 0.08}, context=node_context(robot))
        node.tick_once()            # initialise() and the first update()

The context is what a run gives its nodes (arborist.mission.Context): the robot, the arm's
kinematics and description, a run report (clocked by the robot), sections and resources as given,
and no live view. The caller owns and closes the robot.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from arborist.mission.context import Context
from arborist.mission.load import Mission
from arborist.mission.report import RunReport
from arborist.robot import RobotDescription


def node_context(
    robot: Any,
    *,
    description: RobotDescription | None = None,
    seed: int = 0,
    sections: Mapping[str, Any] | None = None,
    resources: Mapping[str, Any] | None = None,
    name: str = "node-test",
) -> Context:
    """A Context for nodes run outside a mission: `robot` (a connected arborist.drivers Robot,
    or None for a node that never moves), `description` (default: the built-in RBE 3001),
    plugin `sections` values and section-built `resources` (e.g. {"world": world})."""
    description = description or RobotDescription.default()
    device = getattr(robot, "device", None) or "test"
    mission = Mission(path=Path(f"<{name}>"), name=name, robot=description, device=str(device))
    clock = robot.now if robot is not None else (lambda: 0.0)
    report = RunReport(name, str(device), seed, clock=clock)
    return Context(
        mission,
        description,
        report,
        robot=robot,
        seed=seed,
        sections=dict(sections or {}),
        resources=dict(resources or {}),
    )
