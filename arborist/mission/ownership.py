"""Load-time check of resource ownership: no two branches of a `parallel` may command the same
resource (arm, gripper, camera or a plugin's own), since a resource has one commander at a time.

A branch's resources are those of every node it can run: its children, the subtrees it calls,
the handlers of its `recover:` nodes.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

from arborist.mission.errors import ErrorCollector
from arborist.mission.types import NodeSpec


def commanders(
    spec: NodeSpec, subtrees: Mapping[str, NodeSpec], via: tuple[str, ...] = ()
) -> dict[str, NodeSpec]:
    """Resource name -> the first node below `spec` (subtrees followed) that commands it."""
    found: dict[str, NodeSpec] = {}
    for node in spec.walk():
        if node.subtree is not None:
            body = subtrees.get(node.subtree)
            if body is not None and node.subtree not in via:
                for name, user in commanders(body, subtrees, (*via, node.subtree)).items():
                    found.setdefault(name, user)
        elif node.node_type is not None:
            for name in node.node_type.resources:
                found.setdefault(name, node)
    return found


def check_parallel_resources(
    roots: list[NodeSpec], subtrees: Mapping[str, NodeSpec], errors: ErrorCollector
) -> None:
    """Report every `parallel` whose branches can command the same resource at once."""
    for root in roots:
        for spec in root.walk():
            if spec.type != "parallel":
                continue
            branches = [commanders(child, subtrees) for child in spec.children]
            for (i, first), (j, second) in itertools.combinations(enumerate(branches), 2):
                # One error per pair of commanders, naming every resource they share.
                pairs: dict[tuple[int, int], list[str]] = {}
                for name in sorted(set(first) & set(second)):
                    pairs.setdefault((id(first[name]), id(second[name])), []).append(name)
                for names in pairs.values():
                    a, b = first[names[0]], second[names[0]]
                    shared = " and ".join(f"the {name}" for name in names)
                    errors.add(
                        spec.mark,
                        f"parallel '{spec.name}': branches {i + 1} and {j + 1} can both command "
                        f"{shared}: {a.type} '{a.name}' at {a.mark} and {b.type} '{b.name}' at "
                        f"{b.mark}; a resource has one commander at a time (run them in a "
                        "sequence)",
                    )
