"""Subtree scopes: which blackboard key a name inside a subtree call means, and the data-flow
check that follows keys across subtree boundaries.

    - subtree: pick                                   # shared: the caller's keys, as before
    - subtree: {name: pick, ports: {target: obj}}     # its own scope; target inside is obj
    - subtree: {name: pick, ports: {target: obj}, auto_remap: true}   # others by their name

In a scoped call a key the subtree uses is its own (private to that call) unless `ports` maps
it to one of the caller's keys; `auto_remap: true` maps every unlisted key to the caller's key
of the same name. A `KeyScope` resolves names to blackboard keys (the builder renames every
node's ports with it; private keys become `/<subtree>-<n>/<key>`), and `check_flow` walks the
tree in the order it runs, through the calls, to report a key read before anything writes it,
a private key written that nothing reads, and a port the subtree never uses.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping
from typing import Any

import msgspec

from arborist.behaviours.params import KEY_PATTERN
from arborist.mission.errors import ErrorCollector, suggest
from arborist.mission.flowtypes import ANY, type_of_kind, type_of_value
from arborist.mission.types import NodeSpec
from arborist.yamlsource import Locations, Mark, Path_

CALL_KEYS = ("name", "ports", "auto_remap")


def parse_subtree_call(
    body: Any,
    body_path: Path_,
    path: Path_,
    mark: Mark,
    locations: Locations,
    errors: ErrorCollector,
) -> NodeSpec | None:
    """`subtree: name` (shared) or `subtree: {name, ports, auto_remap}` (scoped)."""
    if isinstance(body, str) and body:
        return NodeSpec(type="subtree", name=body, mark=mark, path=path, subtree=body)
    if not isinstance(body, dict):
        errors.add(
            locations.of(body_path),
            "subtree: expected the name of a subtree, or {name: ..., ports: {inner: outer}}",
        )
        return None
    for key in body:
        if key not in CALL_KEYS:
            errors.add(
                locations.of((*body_path, key)),
                f"subtree: unknown parameter '{key}'{suggest(str(key), CALL_KEYS)}; "
                f"it takes: {', '.join(CALL_KEYS)} (and conditions)",
            )
    name = body.get("name")
    if not isinstance(name, str) or not name:
        errors.add(locations.of(body_path), "subtree: needs 'name', the subtree to call")
        return None
    spec = NodeSpec(type="subtree", name=name, mark=mark, path=path, subtree=name, scoped=True)
    auto = body.get("auto_remap", False)
    if not isinstance(auto, bool):
        errors.add(locations.of((*body_path, "auto_remap")), "subtree: auto_remap: true or false")
    else:
        spec.auto_remap = auto
    ports = body.get("ports", {})
    if ports is None:
        ports = {}
    if not isinstance(ports, dict):
        errors.add(
            locations.of((*body_path, "ports")),
            "subtree: ports: expected a mapping of the subtree's key: the caller's key",
        )
        return spec
    for inner, outer in ports.items():
        where = locations.of((*body_path, "ports", inner))
        if not KEY_PATTERN.match(str(inner)):
            errors.add(where, f"subtree: ports: '{inner}' is not a blackboard key name")
        elif not isinstance(outer, str) or not KEY_PATTERN.match(outer):
            errors.add(where, f"subtree: ports: {inner}: expected a key name, got {outer!r}")
        else:
            spec.ports[str(inner)] = outer
            spec.port_marks[str(inner)] = where
    return spec


class KeyScope(msgspec.Struct, frozen=True):
    """Resolves a name used inside a (possibly nested) subtree call to a blackboard key."""

    prefix: str | None = None
    ports: Mapping[str, str] = msgspec.field(default_factory=dict)
    outer: KeyScope | None = None
    auto_remap: bool = False
    subtree: str = ""
    call: Mark | None = None

    def key(self, name: str) -> str:
        """The blackboard key behind `name` in this scope."""
        if self.outer is None:
            return name
        if name in self.ports:
            return self.outer.key(self.ports[name])
        if self.auto_remap:
            return self.outer.key(name)
        return f"{self.prefix}/{name}"

    def is_private(self, name: str) -> bool:
        """Whether `name` is this call's own key (not reaching the caller)."""
        if self.outer is None:
            return False
        if name in self.ports or self.auto_remap:
            return self.outer.is_private(self.ports.get(name, name))
        return True

    def enter(self, call: NodeSpec, number: int) -> KeyScope:
        """The scope inside `call` (a subtree reference); shared calls keep this one."""
        if not call.scoped:
            return self
        return KeyScope(
            prefix=f"/{call.subtree}-{number}",
            ports=dict(call.ports),
            outer=self,
            auto_remap=call.auto_remap,
            subtree=str(call.subtree),
            call=call.mark,
        )

    def where(self) -> str:
        """' (in subtree pick, called at m.yaml:3:5)' for messages, '' at the root."""
        scope, chain = self, []
        while scope is not None and scope.outer is not None:
            if scope.subtree:
                chain.append(f"subtree {scope.subtree}, called at {scope.call}")
            scope = scope.outer
        return f" (in {'; in '.join(chain)})" if chain else ""


ROOT = KeyScope()


def subtree_keys(spec: NodeSpec, subtrees: Mapping[str, NodeSpec], via=()) -> set[str]:
    """Every name the nodes of `spec` use for blackboard keys (shared calls followed)."""
    found: set[str] = set()
    for node in spec.walk():
        if node.subtree is not None:
            body = subtrees.get(node.subtree)
            if body is None or node.subtree in via:
                continue
            if node.scoped:
                found |= {outer for outer in node.ports.values()}
                if node.auto_remap:
                    found |= subtree_keys(body, subtrees, (*via, node.subtree))
            else:
                found |= subtree_keys(body, subtrees, (*via, node.subtree))
            continue
        found |= set(node.keys.values())
        if node.conditions:
            found |= node.conditions.reads() | node.conditions.post_reads()
            found |= node.conditions.writes()
    return found


# ----------------------------------------------------------------------------- data flow
class _Flow(msgspec.Struct):
    mission: Any
    errors: ErrorCollector
    reported: set = msgspec.field(default_factory=set)
    reads: set[str] = msgspec.field(default_factory=set)
    private_writes: dict[str, tuple[NodeSpec, str, KeyScope]] = msgspec.field(default_factory=dict)
    types: dict[str, str] = msgspec.field(default_factory=dict)
    numbers: Iterator[int] = msgspec.field(default_factory=lambda: itertools.count(1))


def check_flow(mission: Any, errors: ErrorCollector, check_types: Any = None) -> None:
    """Walk the tree in run order through its subtree calls; report every key read before it is
    written, every private key of a scoped call written but never read, every unused port.

    check_types(spec, types_of) type-checks a node's conditions, `types_of(name)` giving the
    type of the key a name means there (before or after the node ran, as the caller asks).
    """
    if mission.tree is None:
        return
    flow = _Flow(mission, errors)
    flow.types = {key: type_of_value(value) for key, value in mission.blackboard.items()}
    _walk(mission.tree, set(mission.blackboard), ROOT, (), flow, check_types)
    for key, (spec, name, scope) in sorted(flow.private_writes.items()):
        if key in flow.reads:
            continue
        errors.add(
            spec.mark,
            f"{spec.type} '{spec.name}' writes blackboard key '{name}', which nothing reads"
            f"{scope.where()}: the key is the subtree's own; to pass it to the caller map it "
            f"at the call with ports: {{{name}: ...}}",
        )


def _read(spec: NodeSpec, name: str, written: set[str], scope: KeyScope, via, flow) -> None:
    key = scope.key(name)
    flow.reads.add(key)
    if key in written:
        return
    report_key = (spec.mark, key, via)
    if report_key in flow.reported:
        return
    flow.reported.add(report_key)
    context = f" (in subtree {' -> '.join(via)})" if via and not scope.where() else scope.where()
    visible = sorted(n for n in _names(written, scope))
    hint = suggest(name, visible)
    available = ", ".join(visible) or "none"
    remedy = "set it under 'blackboard:'"
    if scope.is_private(name):
        remedy = f"map it at the call with ports: {{{name}: ...}}"
    flow.errors.add(
        spec.mark,
        f"{spec.type} '{spec.name}' reads blackboard key '{name}', which nothing before it "
        f"writes{context}{hint}; written before it: {available} (or {remedy})",
    )


def _names(written: set[str], scope: KeyScope) -> list[str]:
    """The written keys as names visible in `scope`."""
    if scope.outer is None:
        return [k for k in written if not k.startswith("/")]
    out = []
    for key in written:
        prefix = f"{scope.prefix}/"
        if key.startswith(prefix):
            out.append(key[len(prefix) :])
    out += [inner for inner in scope.ports if scope.key(inner) in written]
    if scope.auto_remap:
        out += [n for n in _names(written, scope.outer) if n not in scope.ports.values()]
    return out


def _write(spec: NodeSpec, name: str, kind: str, scope: KeyScope, flow: _Flow) -> str:
    key = scope.key(name)
    flow.types[key] = kind if flow.types.get(key, kind) == kind else ANY
    if scope.is_private(name) and key not in flow.private_writes:
        flow.private_writes[key] = (spec, name, scope)
    return key


def _walk(spec, written, scope, via, flow, check_types) -> set[str]:
    mission = flow.mission
    if spec.subtree is not None:
        body = mission.subtrees.get(spec.subtree)
        if body is None or spec.subtree in via:
            return written
        inner = scope.enter(spec, next(flow.numbers))
        if spec.scoped:
            _check_ports(spec, body, mission.subtrees, flow.errors)
        _conditions_before(spec, written, scope, via, flow, check_types)
        written = _walk(body, written, inner, (*via, spec.subtree), flow, check_types)
        return _conditions_after(spec, written, scope, via, flow, check_types)
    node_type = spec.node_type
    if node_type is None:
        return written
    _conditions_before(spec, written, scope, via, flow, check_types)
    for port_name in node_type.inputs:
        name = spec.keys.get(port_name)
        if name is not None:
            _read(spec, name, written, scope, via, flow)
    written = set(written)
    for port_name, port in node_type.outputs.items():
        if port_name in spec.keys:
            written.add(_write(spec, spec.keys[port_name], type_of_kind(port.kind), scope, flow))
    if spec.type == "parallel":
        after = set(written)
        for child in spec.children:
            after |= _walk(child, written, scope, via, flow, check_types)
        written = after
    else:
        for child in spec.children:
            written = _walk(child, written, scope, via, flow, check_types)
    return _conditions_after(spec, written, scope, via, flow, check_types)


def _types_of(scope: KeyScope, flow: _Flow):
    return lambda name: flow.types.get(scope.key(name), ANY)


def _conditions_before(spec, written, scope, via, flow, check_types) -> None:
    if not spec.conditions:
        return
    for name in sorted(spec.conditions.reads()):
        _read(spec, name, written, scope, via, flow)
    if check_types is not None:
        check_types(spec, "before", _types_of(scope, flow))


def _conditions_after(spec, written, scope, via, flow, check_types) -> set[str]:
    if not spec.conditions:
        return written
    after = set(written)
    for name in sorted(spec.conditions.post_reads()):
        _read(spec, name, after, scope, via, flow)
    if check_types is not None:
        check_types(spec, "after", _types_of(scope, flow))
    for name in spec.conditions.writes():
        after.add(_write(spec, name, ANY, scope, flow))
    return after


def _check_ports(call: NodeSpec, body: NodeSpec, subtrees, errors: ErrorCollector) -> None:
    used = subtree_keys(body, subtrees, (call.subtree,))
    for inner in call.ports:
        if inner in used:
            continue
        defined = body.mark
        errors.add(
            call.port_marks.get(inner, call.mark),
            f"subtree '{call.subtree}' (defined at {defined}) uses no blackboard key "
            f"'{inner}'{suggest(inner, used)}; it uses: {', '.join(sorted(used)) or 'none'}",
        )
