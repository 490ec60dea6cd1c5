"""The packet codec, built at import from the protocol spec: named fields <-> 64-byte reports.

A report is a uint32 server ID and fifteen float32 slots, little-endian. Requests are encoded from
named fields ({"position[0]": 512.0, ...}) and checked against the spec's min/max, integer and enum
constraints before any byte is produced; replies are decoded into named fields, and an error reply
(ID 99) becomes a `DeviceRejected` naming the server, the reason and the slot.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from arborist.drivers.errors import DeviceRejected, FieldError, MalformedReport
from arborist.drivers.spec import FieldSpec, ProtocolSpec, ServerSpec, load_spec

ReportLike = bytes | bytearray | memoryview
FLOAT32_MAX = struct.unpack("<f", b"\xff\xff\x7f\x7f")[0]


@dataclass(frozen=True)
class Message:
    """A decoded report: the server's name and ID and its named field values."""

    server: str
    id: int
    fields: dict[str, float]


class _Layout:
    """One direction of one server: field specs by name, and the slot order."""

    def __init__(self, server: ServerSpec, fields: tuple[FieldSpec, ...]):
        self.server = server
        self.fields = {f.name: f for f in fields}
        self.by_slot = {f.slot: f for f in fields}


class Codec:
    """Encoder and decoder for every server of a `ProtocolSpec`."""

    def __init__(self, spec: ProtocolSpec):
        self.spec = spec
        self.report_bytes = spec.report_bytes
        self._struct = struct.Struct(f"<I{spec.slots}f")
        self._slots = spec.slots
        self._requests = {
            s.name: _Layout(s, s.request) for s in spec.servers.values() if s.request is not None
        }
        self._replies = {
            s.name: _Layout(s, s.reply) for s in spec.servers.values() if s.reply is not None
        }
        self._name_by_id = {s.id: s.name for s in spec.servers.values()}
        self.ids = {s.name: s.id for s in spec.servers.values()}
        self.error_id = spec.servers["error"].id
        self._reason_by_code = {code: (name, doc) for name, (code, doc) in spec.reasons.items()}

    # ----------------------------------------------------------------------------- encoding
    def encode_request(
        self, server: str | int, fields: Mapping[str, Any] | None = None, *, partial: bool = False
    ) -> bytes:
        """A request report for `server` from named fields; FieldError on bad input.

        Every request field must be given unless `partial`, which fills the missing ones with 0.
        """
        return self._encode(self._layout(self._requests, server, "request"), fields, partial)

    def encode_reply(
        self, server: str | int, fields: Mapping[str, Any] | None = None, *, partial: bool = False
    ) -> bytes:
        """A reply report, as the device would send it (for simulators, fakes and vectors)."""
        return self._encode(self._layout(self._replies, server, "reply"), fields, partial)

    def _layout(self, table: dict[str, _Layout], server: str | int, direction: str) -> _Layout:
        name = self._name_by_id.get(server, server) if isinstance(server, int) else server
        if name not in table:
            known = ", ".join(table)
            raise FieldError(f"no server {server!r} has a {direction}; servers with one: {known}")
        return table[name]

    def _encode(self, layout: _Layout, fields: Mapping[str, Any] | None, partial: bool) -> bytes:
        fields = dict(fields or {})
        server = layout.server.name
        unknown = [k for k in fields if k not in layout.fields]
        if unknown:
            raise FieldError(
                f"server '{server}': unknown field(s) {', '.join(map(repr, unknown))}; "
                f"expected {', '.join(layout.fields) or 'no fields'}"
            )
        missing = [k for k in layout.fields if k not in fields]
        if missing and not partial:
            raise FieldError(f"server '{server}': missing field(s) {', '.join(missing)}")
        slots = [0.0] * self._slots
        for name, spec in layout.fields.items():
            if name in fields:
                slots[spec.slot] = _check_value(server, spec, fields[name])
        return self._struct.pack(layout.server.id, *slots)

    # ----------------------------------------------------------------------------- decoding
    def unpack(self, report: ReportLike) -> tuple[int, tuple[float, ...]]:
        """The raw server ID and slot values of a report; MalformedReport if not report-sized."""
        if not isinstance(report, bytes | bytearray | memoryview):
            raise MalformedReport(f"a report must be bytes, got {type(report).__name__}")
        if len(report) != self.report_bytes:
            raise MalformedReport(f"a report must be {self.report_bytes} bytes, got {len(report)}")
        server_id, *values = self._struct.unpack(report)
        return server_id, tuple(values)

    def unpack_array(self, report: ReportLike) -> tuple[int, np.ndarray]:
        """Like `unpack`, with the slots as a read-only float32 array (the driver's fast path)."""
        if not isinstance(report, bytes | bytearray | memoryview):
            raise MalformedReport(f"a report must be bytes, got {type(report).__name__}")
        if len(report) != self.report_bytes:
            raise MalformedReport(f"a report must be {self.report_bytes} bytes, got {len(report)}")
        values = np.frombuffer(report, dtype="<f4", count=self._slots, offset=4)
        return int.from_bytes(report[:4], "little"), values

    def decode_reply(self, report: ReportLike, expect: str | None = None) -> Message:
        """Decode a device reply into named fields.

        Raises DeviceRejected for an error reply (ID 99), and MalformedReport for a wrong length,
        an unknown ID, a reply to another server than `expect`, or a non-finite field value.
        """
        server_id, values = self.unpack(report)
        if server_id == self.error_id:
            raise self.rejection(values)
        name = self._name_by_id.get(server_id)
        if name is None or name not in self._replies:
            raise MalformedReport(f"reply carries unknown server ID {server_id}")
        if expect is not None and name != expect:
            raise MalformedReport(f"expected a '{expect}' reply, got '{name}' (id {server_id})")
        return self._decode(self._replies[name], server_id, values)

    def decode_request(self, report: ReportLike) -> Message:
        """Decode a host request (what the firmware does; used by fakes and the mock device)."""
        server_id, values = self.unpack(report)
        name = self._name_by_id.get(server_id)
        if name is None or name not in self._requests:
            raise MalformedReport(f"request carries unknown server ID {server_id}")
        return self._decode(self._requests[name], server_id, values)

    def _decode(self, layout: _Layout, server_id: int, values: tuple[float, ...]) -> Message:
        fields: dict[str, float] = {}
        for name, spec in layout.fields.items():
            value = values[spec.slot]
            if not math.isfinite(value):
                raise MalformedReport(
                    f"'{layout.server.name}' report: slot {spec.slot} ({name}) is {value}"
                )
            fields[name] = value
        return Message(layout.server.name, server_id, fields)

    def rejection(self, values: tuple[float, ...]) -> DeviceRejected | MalformedReport:
        """The DeviceRejected an error report's slots describe (MalformedReport if garbled)."""
        error = self._replies["error"].fields
        raw = {name: values[spec.slot] for name, spec in error.items()}
        if not all(math.isfinite(v) and v == int(v) for v in raw.values()):
            return MalformedReport(f"error report with non-integer fields {raw}")
        offending_id = int(raw["offending_id"])
        code = int(raw["reason"])
        slot = int(raw["field_slot"])
        server = self._name_by_id.get(offending_id, f"unknown server {offending_id}")
        reason, doc = self._reason_by_code.get(code, (f"unknown reason code {code}", ""))
        layout = self._requests.get(server)
        spec = layout.by_slot.get(slot) if layout is not None else None
        return DeviceRejected(
            server, offending_id, reason, code, slot, spec.name if spec else None, doc
        )

    def packer(self, server: str, names: list[str]):
        """A fast encoder for one request: packer(values) -> report, values in `names` order.

        It skips the per-field checks of `encode_request`, so the caller must have validated the
        values (the driver's setpoint path, after its joint-limit check); other slots are 0.
        """
        layout = self._layout(self._requests, server, "request")
        slots = [layout.fields[name].slot for name in names]
        server_id = layout.server.id
        size = self._slots
        report = struct.Struct(f"<I{size}f")  # float32 slots, rounded to nearest as numpy does

        def pack_values(values) -> bytes:
            out = [0.0] * size
            for slot, value in zip(slots, values, strict=True):
                out[slot] = value
            return report.pack(server_id, *out)

        return pack_values

    def server_id(self, name: str) -> int:
        """The numeric ID of a server named in the spec."""
        return self.spec.server(name).id

    def request_field(self, server: str, field: str) -> FieldSpec:
        """The spec of one request field (its slot, unit and min/max)."""
        return self._layout(self._requests, server, "request").fields[field]

    def slot_of(self, server: str, field: str, direction: str = "reply") -> int:
        """The payload slot of a field (fast paths index the raw slots with it)."""
        table = self._replies if direction == "reply" else self._requests
        return self._layout(table, server, direction).fields[field].slot


def _check_value(server: str, spec: FieldSpec, value: Any) -> float:
    where = f"server '{server}' field '{spec.name}'"
    if spec.values and isinstance(value, str):
        choices = dict(spec.values)
        if value not in choices:
            raise FieldError(f"{where}: {value!r} is not one of {', '.join(choices)}")
        return float(choices[value])
    if isinstance(value, bool):
        value = float(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise FieldError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise FieldError(f"{where}: must be finite, got {number}")
    if spec.minimum is not None and number < spec.minimum:
        raise FieldError(f"{where}: {number} is below its minimum {spec.minimum} {spec.unit}")
    if spec.maximum is not None and number > spec.maximum:
        raise FieldError(f"{where}: {number} is above its maximum {spec.maximum} {spec.unit}")
    if (spec.integer or spec.values) and number != int(number):
        raise FieldError(f"{where}: must be a whole number, got {number}")
    if spec.values and int(number) not in dict(spec.values).values():
        names = ", ".join(f"{k}={v}" for k, v in spec.values)
        raise FieldError(f"{where}: {number} names nothing; expected one of {names}")
    if abs(number) > FLOAT32_MAX:
        raise FieldError(f"{where}: {number} does not fit a float32")
    return number


def load_codec() -> Codec:
    """A codec for the spec found by `arborist.drivers.spec.find_spec`."""
    return Codec(load_spec())


CODEC: Codec = load_codec()
"""The codec for the installed protocol spec, built once at import."""
