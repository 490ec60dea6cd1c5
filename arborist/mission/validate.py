"""Whole-mission checks after parsing: subtree references, per-type rules, `recover:` codes,
resources shared by `parallel` branches, and data flow with the conditions' types.

Data flow (arborist.mission.scopes): walking the tree in the order it runs, through subtree
calls and their scopes, every blackboard key a node (or its conditions) reads must be in the
mission's initial `blackboard:` or written by a node before it. Children of a `parallel` run
together, so a sibling's writes do not count for them.
"""

from __future__ import annotations

from pathlib import Path

from arborist.mission.conditions import check_conditions
from arborist.mission.errors import ErrorCollector, Issue, suggest
from arborist.mission.load import Mission, load_mission
from arborist.mission.ownership import check_parallel_resources
from arborist.mission.recover import check_recovery
from arborist.mission.registry import Registry
from arborist.mission.scopes import check_flow
from arborist.mission.types import NodeSpec


def _source_dir(mission: Mission, spec: NodeSpec) -> Path:
    for source in mission.files:
        if str(source.path) == spec.mark.file:
            return source.base_dir
    return mission.path.parent


def _check_nodes(mission: Mission, errors: ErrorCollector) -> None:
    roots = [*mission.subtrees.values(), *([mission.tree] if mission.tree else [])]
    locations = {str(s.path): s.locations for s in mission.files}
    for root in roots:
        for spec in root.walk():
            if spec.subtree is not None and spec.subtree not in mission.subtrees:
                if spec.subtree not in mission.subtree_marks:
                    known = list(mission.subtree_marks)
                    errors.add(
                        spec.mark,
                        f"unknown subtree '{spec.subtree}'{suggest(spec.subtree, known)}"
                        + (f"; defined: {', '.join(known)}" if known else "; none defined"),
                    )
            if spec.node_type is not None and spec.node_type.check is not None:
                scope = errors.scope(
                    locations[spec.mark.file],
                    (*spec.path, spec.type),
                    _source_dir(mission, spec),
                )
                spec.node_type.check(spec, scope)


def _check_recursion(mission: Mission, errors: ErrorCollector) -> None:
    def refs(spec: NodeSpec) -> list[NodeSpec]:
        return [s for s in spec.walk() if s.subtree is not None]

    def visit(name: str, chain: list[str]) -> None:
        spec = mission.subtrees.get(name)
        if spec is None:
            return
        for ref in refs(spec):
            if ref.subtree in chain or ref.subtree == name:
                cycle = " -> ".join([*chain, name, ref.subtree])
                errors.add(ref.mark, f"subtree recursion: {cycle}")
            elif ref.subtree is not None:
                visit(ref.subtree, [*chain, name])

    for name in mission.subtrees:
        visit(name, [])


def check_mission(mission: Mission, errors: ErrorCollector) -> None:
    """Run the whole-mission checks, adding problems to `errors`."""
    _check_nodes(mission, errors)
    _check_recursion(mission, errors)
    roots = [*mission.subtrees.values(), *([mission.tree] if mission.tree else [])]
    locations = {str(s.path): s.locations for s in mission.files}
    check_recovery(roots, mission.subtrees, locations, errors)
    check_parallel_resources(roots, mission.subtrees, errors)
    check_flow(
        mission,
        errors,
        lambda spec, phase, types_of: check_conditions(spec.conditions, phase, types_of, errors),
    )


def validate_mission(
    path: str | Path, registry: Registry | None = None, *, world: str | Path | None = None
) -> tuple[Mission, list[Issue]]:
    """Load and check a mission; returns it with every problem found (empty when valid)."""
    errors = ErrorCollector()
    mission = load_mission(path, errors, registry, world=world)
    if not errors.issues or mission.tree is not None:
        check_mission(mission, errors)
    return mission, sorted(set(errors.issues))
