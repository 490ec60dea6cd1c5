"""The wire protocol spec (firmware/protocol/protocol.yaml), located and validated.

The spec is the single source of truth for server IDs, slot layouts, ranges, flags and reason
codes; the codec is built from it at import. It is found, in order, at $ARBORIST_PROTOCOL_SPEC,
inside the installed package (arborist/drivers/protocol.yaml, for a build that ships it), and in
the source tree (arborist/../firmware/protocol/protocol.yaml, for the editable install).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from arborist.drivers.errors import ProtocolSpecError
from arborist.yamlsource import FieldReader, Locations, YamlSyntaxError, load_yaml

SPEC_ENV = "ARBORIST_PROTOCOL_SPEC"
JOINTS = 3
"""Joint-indexed fields `name[j]` expand over this many joints (the spec's three-joint arm)."""


@dataclass(frozen=True)
class FieldSpec:
    """One float32 payload slot of a message, with its unit and the spec's constraints."""

    name: str
    slot: int
    unit: str
    minimum: float | None = None
    maximum: float | None = None
    integer: bool = False
    values: tuple[tuple[str, int], ...] = ()
    doc: str = ""


@dataclass(frozen=True)
class ServerSpec:
    """A server: its ID and the fields of its request and reply (None: never sent that way)."""

    name: str
    id: int
    doc: str
    request: tuple[FieldSpec, ...] | None
    reply: tuple[FieldSpec, ...] | None


@dataclass(frozen=True)
class ProtocolSpec:
    """The whole protocol, validated."""

    source: str
    version: int
    report_bytes: int
    id_bytes: int
    slots: int
    vid: int
    pid: int
    interval_ms: int
    servers: dict[str, ServerSpec]
    flags: dict[str, int]
    reasons: dict[str, tuple[int, str]]

    def server(self, key: str | int) -> ServerSpec:
        """A server by name or numeric ID; ProtocolSpecError-free KeyError naming the choices."""
        for server in self.servers.values():
            if server.name == key or server.id == key:
                return server
        raise KeyError(f"unknown server {key!r}; the spec defines {', '.join(self.servers)}")


def spec_candidates() -> list[Path]:
    """Where the spec is looked for, in order."""
    found: list[Path] = []
    env = os.environ.get(SPEC_ENV)
    if env:
        found.append(Path(env))
    found.append(Path(str(resources.files("arborist.drivers") / "protocol.yaml")))
    found.append(Path(__file__).resolve().parents[2] / "firmware" / "protocol" / "protocol.yaml")
    return found


def find_spec() -> Path:
    """The path of the protocol spec; ProtocolSpecError listing every place tried if absent."""
    env = os.environ.get(SPEC_ENV)
    if env and not Path(env).is_file():
        raise ProtocolSpecError(f"${SPEC_ENV} names {env}, which is not a file")
    candidates = spec_candidates()
    for path in candidates:
        if path.is_file():
            return path
    tried = "\n  ".join(str(p) for p in candidates)
    raise ProtocolSpecError(
        f"protocol spec protocol.yaml not found; tried:\n  {tried}\n"
        f"set ${SPEC_ENV} to firmware/protocol/protocol.yaml of an arborist checkout"
    )


class _Reader(FieldReader[ProtocolSpecError]):
    """Spec fields checked against a Python type (int, str, dict, ...) rather than a unit."""

    def __init__(self, locations: Locations) -> None:
        super().__init__(locations, ProtocolSpecError)

    def typed(
        self, data: Any, path: tuple, key: str, kind: type | tuple, default: Any = ...
    ) -> Any:
        """The value of `key`, an instance of `kind`; a bool is only taken where `kind` says so."""
        if not isinstance(data, dict):
            raise self.fail(path, "expected a mapping")
        value = self.get(data, path, key, default)
        if key not in data:
            return value
        if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
            raise self.fail((*path, key), f"expected {kind}, got {value!r}")
        if not isinstance(value, kind):
            raise self.fail((*path, key), f"expected {kind}, got {value!r}")
        return value


def _fields(reader: _Reader, items: Any, path: tuple, slots: int) -> tuple[FieldSpec, ...]:
    if not isinstance(items, list):
        raise reader.fail(path, "expected a list of fields")
    fields: list[FieldSpec] = []
    for index, item in enumerate(items):
        where = (*path, index)
        name = reader.typed(item, where, "name", str)
        unit = reader.typed(item, where, "unit", str)
        number = (int, float)
        minimum = reader.typed(item, where, "min", number, None)
        maximum = reader.typed(item, where, "max", number, None)
        integer = reader.typed(item, where, "integer", bool, False)
        values_map = reader.typed(item, where, "values", dict, {})
        values = tuple((str(k), int(v)) for k, v in values_map.items())
        doc = reader.typed(item, where, "doc", str, "")
        common = dict(
            unit=unit,
            minimum=None if minimum is None else float(minimum),
            maximum=None if maximum is None else float(maximum),
            integer=integer,
            values=values,
            doc=doc,
        )
        if name.endswith("[j]"):
            base = reader.typed(item, where, "base", int)
            stride = reader.typed(item, where, "stride", int)
            stem = name[:-3]
            for j in range(JOINTS):
                fields.append(FieldSpec(name=f"{stem}[{j}]", slot=base + stride * j, **common))
        else:
            slot = reader.typed(item, where, "slot", int)
            fields.append(FieldSpec(name=name, slot=slot, **common))
    seen: dict[int, str] = {}
    for field in fields:
        if not 0 <= field.slot < slots:
            raise reader.fail(
                path, f"field {field.name} has slot {field.slot}, not in 0..{slots - 1}"
            )
        if field.slot in seen:
            raise reader.fail(
                path, f"fields {seen[field.slot]} and {field.name} share slot {field.slot}"
            )
        seen[field.slot] = field.name
    return tuple(fields)


def parse_spec(data: Any, locations: Locations) -> ProtocolSpec:
    """Validate parsed spec YAML; errors name file:line:col and the field."""
    r = _Reader(locations)
    report_bytes = r.typed(data, (), "report_bytes", int)
    id_bytes = r.typed(data, (), "id_bytes", int)
    slots = r.typed(data, (), "slots", int)
    if id_bytes != 4 or report_bytes != id_bytes + 4 * slots:
        raise r.fail(("report_bytes",), "expected a 4-byte ID followed by `slots` float32 values")
    if r.typed(data, (), "byte_order", str) != "little":
        raise r.fail(("byte_order",), "only little-endian reports are supported")
    usb = r.typed(data, (), "usb", dict)
    servers: dict[str, ServerSpec] = {}
    ids: dict[int, str] = {}
    for name, body in r.typed(data, (), "servers", dict).items():
        where = ("servers", name)
        server_id = r.typed(body, where, "id", int)
        if server_id in ids:
            raise r.fail((*where, "id"), f"id {server_id} is already used by {ids[server_id]}")
        ids[server_id] = name
        request = body.get("request") if isinstance(body, dict) else None
        reply = body.get("reply") if isinstance(body, dict) else None
        servers[name] = ServerSpec(
            name=name,
            id=server_id,
            doc=str(r.typed(body, where, "doc", str, "")).strip(),
            request=None if request is None else _fields(r, request, (*where, "request"), slots),
            reply=None if reply is None else _fields(r, reply, (*where, "reply"), slots),
        )
    for required in ("status", "setpoint", "pid_config", "calibration", "gripper", "error"):
        if required not in servers:
            raise r.fail(("servers",), f"missing server '{required}'")
    flags = {
        name: r.typed(body, ("flags", name), "bit", int)
        for name, body in r.typed(data, (), "flags", dict).items()
    }
    reasons = {
        name: (
            r.typed(body, ("reasons", name), "code", int),
            r.typed(body, ("reasons", name), "doc", str, ""),
        )
        for name, body in r.typed(data, (), "reasons", dict).items()
    }
    return ProtocolSpec(
        source=locations.file,
        version=r.typed(data, (), "version", int),
        report_bytes=report_bytes,
        id_bytes=id_bytes,
        slots=slots,
        vid=r.typed(usb, ("usb",), "vid", int),
        pid=r.typed(usb, ("usb",), "pid", int),
        interval_ms=r.typed(usb, ("usb",), "interval_ms", int),
        servers=servers,
        flags=flags,
        reasons=reasons,
    )


def load_spec(path: str | Path | None = None) -> ProtocolSpec:
    """Load and validate the protocol spec (found with `find_spec` unless a path is given)."""
    path = Path(path) if path is not None else find_spec()
    try:
        data, locations = load_yaml(path)
    except (YamlSyntaxError, FileNotFoundError) as error:
        raise ProtocolSpecError(str(error)) from None
    return parse_spec(data, locations)
