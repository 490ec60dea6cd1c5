"""NodeSpecs to py_trees behaviours. Run only on a validated mission.

Every built behaviour carries `arborist_type` (its node type) and `arborist_mark` (where it is
written, file:line:col), which the run report, the terminal view and tick observers use.
"""

from __future__ import annotations

import py_trees

from arborist.mission.context import Context
from arborist.mission.load import Mission
from arborist.mission.types import NodeSpec


def build_node(
    spec: NodeSpec, mission: Mission, context: Context | None, via: tuple[str, ...] = ()
) -> py_trees.behaviour.Behaviour:
    """Build one node and its children (subtree references expanded, each a fresh copy)."""
    if spec.subtree is not None:
        if spec.subtree in via:
            raise ValueError(f"{spec.mark}: subtree recursion through '{spec.subtree}'")
        body = mission.subtrees[spec.subtree]
        node = build_node(body, mission, context, (*via, spec.subtree))
        if body.name == body.type:
            node.name = spec.subtree
        return node
    if spec.node_type is None:
        raise ValueError(f"{spec.mark}: node '{spec.type}' was not validated")
    children = [build_node(child, mission, context, via) for child in spec.children]
    node = spec.node_type.factory(spec.name, dict(spec.params), dict(spec.keys), children, context)
    node.arborist_type = spec.type
    node.arborist_mark = str(spec.mark)
    return node


def build_tree(mission: Mission, context: Context | None) -> py_trees.behaviour.Behaviour:
    """The mission's whole tree as a py_trees root behaviour."""
    if mission.tree is None:
        raise ValueError(f"{mission.path}: the mission has no tree")
    return build_node(mission.tree, mission, context)
