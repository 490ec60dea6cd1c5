"""Who commands what: the resources a node declares it commands, held by one node at a time.

A node class lists the resources it commands in `resources` (`("arm", "gripper")`); besides the
cell's devices (`arm`, `gripper`, `camera`) a plugin may name its own (`conveyor`). At run time a
node claims its resources when it starts and releases them when it stops (success, failure or
halt); a node that starts while another holds one of them fails with the reason code
`resource_busy` and the holder's name and place. At load time, `parallel_conflicts` finds the
branches of a `parallel` that could command the same resource at once.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any

ARM = "arm"
GRIPPER = "gripper"
CAMERA = "camera"
DEVICES = (ARM, GRIPPER, CAMERA)
RESOURCE_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
BUSY = "resource_busy"
"""The failure code of a node that could not claim a resource."""


def describe_node(node: Any) -> str:
    """The node as errors name it: type, name, place ("home 'Home' at m.yaml:3:5")."""
    kind = getattr(node, "arborist_type", None) or getattr(node, "type_name", "") or "node"
    mark = getattr(node, "arborist_mark", "")
    return f"{kind} '{node.name}'" + (f" at {mark}" if mark else "")


def check_resource_names(names: Iterable[Any]) -> str | None:
    """What is wrong with a class's `resources` declaration, or None."""
    names = list(names)
    for name in names:
        if not isinstance(name, str) or not RESOURCE_NAME.match(name):
            return f"resources: {name!r} is not a resource name like 'arm' or 'conveyor'"
    if len(set(names)) != len(names):
        return f"resources: {names} names a resource twice"
    return None


class ResourceOwners:
    """The run's table of held resources: name -> the node commanding it."""

    def __init__(self) -> None:
        self._holders: dict[str, Any] = {}

    def claim(self, node: Any, names: Iterable[str]) -> str | None:
        """Give `node` every resource in `names`, or none of them: None, or why not."""
        names = tuple(names)
        for name in names:
            holder = self._holders.get(name)
            if holder is not None and holder is not node:
                return f"resource '{name}' is held by {describe_node(holder)}"
        for name in names:
            self._holders[name] = node
        return None

    def release(self, node: Any) -> None:
        """Free every resource `node` holds."""
        for name in [n for n, holder in self._holders.items() if holder is node]:
            del self._holders[name]

    def holder(self, name: str) -> Any:
        """The node holding `name`, or None."""
        return self._holders.get(name)

    def held(self) -> dict[str, str]:
        """Resource name -> the holder's description, for messages and reports."""
        return {name: describe_node(node) for name, node in sorted(self._holders.items())}
