"""NodeSpecs to py_trees behaviours. Run only on a validated mission.

Every built behaviour carries `arborist_type` (its node type) and `arborist_mark` (where it is
written, file:line:col), which the run report, the terminal view and tick observers use.
Subtree calls are expanded (a fresh copy each), their blackboard names resolved through their
scope (arborist.mission.scopes); conditions and post-actions are attached to the node they are
written on (arborist.mission.conditions).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import py_trees

from arborist.mission.conditions import attach_conditions
from arborist.mission.context import Context
from arborist.mission.load import Mission
from arborist.mission.scopes import ROOT, KeyScope
from arborist.mission.types import NodeSpec


def build_node(
    spec: NodeSpec,
    mission: Mission,
    context: Context | None,
    via: tuple[str, ...] = (),
    scope: KeyScope = ROOT,
    numbers: Iterator[int] | None = None,
) -> py_trees.behaviour.Behaviour:
    """Build one node and its children; `scope` names the blackboard keys of a subtree call."""
    numbers = numbers if numbers is not None else itertools.count(1)
    if spec.subtree is not None:
        if spec.subtree in via:
            raise ValueError(f"{spec.mark}: subtree recursion through '{spec.subtree}'")
        body = mission.subtrees[spec.subtree]
        inner = scope.enter(spec, next(numbers))
        node = build_node(body, mission, context, (*via, spec.subtree), inner, numbers)
        if body.name == body.type:
            node.name = spec.subtree
        return _conditioned(node, spec, scope, context)
    if spec.node_type is None:
        raise ValueError(f"{spec.mark}: node '{spec.type}' was not validated")
    children = [build_node(c, mission, context, via, scope, numbers) for c in spec.children]
    keys = {port: scope.key(key) for port, key in spec.keys.items()}
    node = spec.node_type.factory(spec.name, dict(spec.params), keys, children, context)
    node.arborist_type = spec.type
    node.arborist_mark = str(spec.mark)
    return _conditioned(node, spec, scope, context)


def _conditioned(node, spec: NodeSpec, scope: KeyScope, context: Context | None):
    if spec.conditions:

        def log(message: str, level: str) -> None:
            if context is not None:
                context.log(message, level=level, node=node.name)

        attach_conditions(node, spec.conditions.renamed(scope.key), log)
    return node


def build_tree(mission: Mission, context: Context | None) -> py_trees.behaviour.Behaviour:
    """The mission's whole tree as a py_trees root behaviour."""
    if mission.tree is None:
        raise ValueError(f"{mission.path}: the mission has no tree")
    return build_node(mission.tree, mission, context)
