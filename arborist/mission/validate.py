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
from arborist.mission.load import Mission, Trust, load_mission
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


#: The most nodes a mission's tree may have once its subtrees are expanded (each use is a copy).
MAX_TREE_NODES = 10_000
#: The longest chain of subtrees using subtrees.
MAX_SUBTREE_DEPTH = 32
#: The deepest the expanded tree may nest (levels of nodes, from the root).
MAX_TREE_DEPTH = 100


class _TreeTooBigError(Exception):
    """The expanded tree passed a limit (already reported); later checks would not end."""


def _check_expansion(mission: Mission, errors: ErrorCollector) -> bool:
    """Report subtree recursion, and a tree too big or nested too deep once its subtrees are
    expanded (a fan-out of subtrees doubles at each level); False when later checks, the build
    and the run must not walk it.

    (nodes, depth) are memoized per subtree, so this costs the written tree, not the expanded
    one, and recursion stays within MAX_TREE_DEPTH frames.
    """
    measured: dict[str, tuple[int, int]] = {}
    total = 0

    def limit(spec: NodeSpec, message: str) -> None:
        errors.add(spec.mark, message)
        raise _TreeTooBigError

    def measure(spec: NodeSpec, chain: tuple[str, ...], level: int) -> tuple[int, int]:
        """(nodes, depth) of spec with its subtrees expanded; `level`: its depth in the tree."""
        name = spec.subtree
        if name is not None:
            if name in chain:
                cycle = " -> ".join([*chain[chain.index(name) :], name])
                errors.add(spec.mark, f"subtree recursion: {cycle}")
                return 0, 0
            if name not in mission.subtrees:
                return 0, 0
            if name not in measured:
                if len(chain) >= MAX_SUBTREE_DEPTH:
                    shown = [*chain[:2], "...", *chain[-2:]] if len(chain) > 5 else list(chain)
                    limit(
                        spec,
                        f"subtrees nest more than {MAX_SUBTREE_DEPTH} deep: "
                        + " -> ".join([*shown, name]),
                    )
                measured[name] = measure(mission.subtrees[name], (*chain, name), level)
            nodes, depth = measured[name]
        else:
            nodes, depth = 1, 1
            for child in spec.children:
                child_nodes, child_depth = measure(child, chain, level + 1)
                nodes += child_nodes
                depth = max(depth, child_depth + 1)
        if level + depth > MAX_TREE_DEPTH:
            limit(
                spec,
                f"the tree nests more than {MAX_TREE_DEPTH} nodes deep once its "
                "subtrees are expanded",
            )
        if nodes > MAX_TREE_NODES:
            limit(
                spec,
                f"the tree has more than {MAX_TREE_NODES} nodes once its subtrees "
                "are expanded (each use of a subtree is a copy)",
            )
        return nodes, depth

    try:
        for name, body in mission.subtrees.items():
            if name not in measured:
                measured[name] = measure(body, (name,), 0)
        if mission.tree is not None:
            total = measure(mission.tree, (), 0)[0]
    except _TreeTooBigError:
        return False
    return total <= MAX_TREE_NODES


def _check_blackboard_types(mission: Mission, errors: ErrorCollector) -> None:
    """A `blackboard:` value a node's input reads must have the port's type, unless some node
    writes that key too (then the run decides which value it reads)."""
    from arborist.behaviours.params import check_type, type_label

    specs = [s for root in [*mission.subtrees.values(), mission.tree] if root for s in root.walk()]
    typed = [s for s in specs if s.node_type is not None]
    written = {s.keys[p] for s in typed for p in s.node_type.outputs if p in s.keys}
    for spec in typed:
        for name, port in spec.node_type.inputs.items():
            key = spec.keys.get(name)
            if key is None or key in written or key not in mission.blackboard:
                continue
            _, problem = check_type(port.kind, mission.blackboard[key])
            if problem:
                errors.add(
                    _blackboard_mark(mission, key),
                    f"blackboard: '{key}' is read by {spec.type} '{spec.name}' ({spec.mark}) as "
                    f"{type_label(port.kind)}: {problem}",
                )


def _blackboard_mark(mission: Mission, key: str):
    return mission.files[0].mark("blackboard", key) if mission.files else mission.tree.mark


def _check_camera_world(mission: Mission, errors: ErrorCollector) -> None:
    """The simulated camera renders the mission's world: a `camera:` with source sim (the
    default) needs a `world:`."""
    camera = mission.sections.get("camera", mission.camera)
    if camera is None or mission.world is not None or not mission.files:
        return
    source = camera.get("source", "sim") if isinstance(camera, dict) else "sim"
    if source == "sim":
        errors.add(
            mission.files[0].mark("camera"),
            "camera: the simulated camera (source: sim) films the mission's world; add a "
            "'world:' file (or give --world), or a real camera source",
        )


def check_mission(mission: Mission, errors: ErrorCollector) -> None:
    """Run the whole-mission checks, adding problems to `errors`. The checks that walk the tree
    with its subtrees expanded run only once the expansion is known to be within the limits."""
    _check_nodes(mission, errors)
    _check_camera_world(mission, errors)
    _check_blackboard_types(mission, errors)
    if not _check_expansion(mission, errors):
        return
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
    path: str | Path,
    registry: Registry | None = None,
    *,
    world: str | Path | None = None,
    trust: Trust | None = None,
) -> tuple[Mission, list[Issue]]:
    """Load and check a mission; returns it with every problem found (empty when valid).

    Validating runs the code of the mission's plugin folders (see `Trust`).
    """
    errors = ErrorCollector()
    mission = load_mission(path, errors, registry, world=world, trust=trust)
    if not errors.issues or mission.tree is not None:
        check_mission(mission, errors)
    return mission, sorted(set(errors.issues))
