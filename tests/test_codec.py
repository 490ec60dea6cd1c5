"""The packet codec: built from the spec, round trips, error replies, and the shared vectors."""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.drivers.base import check_home_offsets
from arborist.drivers.codec import CODEC, Codec
from arborist.drivers.errors import (
    DeviceError,
    DeviceRejected,
    FieldError,
    MalformedReport,
    ProtocolSpecError,
)
from arborist.drivers.spec import find_spec, load_spec, parse_spec
from arborist.robot import RobotDescription
from arborist.yamlsource import load_yaml, parse_yaml

ROBOT = RobotDescription.default()
SPEC_PATH = Path(__file__).resolve().parents[1] / "firmware" / "protocol" / "protocol.yaml"
VECTORS = SPEC_PATH.parent / "vectors.json"
RAW = load_yaml(SPEC_PATH)[0]


def test_codec_follows_the_spec_file():
    """IDs and slot layouts come from protocol.yaml, not from numbers in the code."""
    assert find_spec().resolve() == SPEC_PATH.resolve()
    for name, body in RAW["servers"].items():
        assert CODEC.ids[name] == body["id"]
    assert CODEC.slot_of("status", "velocity[2]") == 1 + 3 * 2
    assert CODEC.slot_of("calibration", "position[2]", "request") == 2
    assert CODEC.report_bytes == RAW["report_bytes"]


def test_setpoint_request_layout():
    fields = {f"position[{j}]": 100.0 * (j + 1) for j in range(3)}
    fields.update({f"velocity[{j}]": -1.5 * j for j in range(3)})
    fields["enable"] = 1
    report = CODEC.encode_request("setpoint", fields)
    server_id, *slots = struct.unpack("<I15f", report)
    assert len(report) == 64
    assert server_id == RAW["servers"]["setpoint"]["id"]
    assert slots[0:9:3] == [100.0, 200.0, 300.0]
    assert slots[1:9:3] == [0.0, -1.5, -3.0]
    assert slots[9] == 1.0
    assert CODEC.decode_request(report).fields == fields


def test_a_velocity_feed_forward_beyond_the_spec_bound_is_refused():
    fields = {f"position[{j}]": 0.0 for j in range(3)}
    fields.update({f"velocity[{j}]": 0.0 for j in range(3)}, enable=1)
    bound = CODEC.request_field("setpoint", "velocity[1]").maximum
    with pytest.raises(FieldError, match=r"velocity\[1\].*above its maximum"):
        CODEC.encode_request("setpoint", {**fields, "velocity[1]": bound * 1.01})


def test_enum_fields_take_names():
    report = CODEC.encode_request("gripper", {"command": "close"})
    assert CODEC.decode_request(report).fields["command"] == 1.0
    with pytest.raises(FieldError, match="not one of"):
        CODEC.encode_request("gripper", {"command": "squeeze"})
    with pytest.raises(FieldError, match="names nothing"):
        CODEC.encode_request("gripper", {"command": 7})


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"kp[0]": -1.0}, "below its minimum"),
        ({"watchdog_ms": 5.0}, "below its minimum"),
        ({"load_cell_samples": 2.5}, "whole number"),
        ({"kd[1]": math.nan}, "must be finite"),
        ({"kp[0]": "fast"}, "expected a number"),
        ({"kq[0]": 1.0}, "unknown field"),
    ],
)
def test_bad_request_fields_are_refused_with_the_field_named(fields, message):
    good = {f"{g}[{j}]": 1.0 for g in ("kp", "ki", "kd") for j in range(3)}
    good.update(gravity_compensation=1, load_cell_samples=16, watchdog_ms=200)
    good.update(feedforward_ttl_ms=100, payload_kg=0.0, polarity_mask=0)
    good.update(fields)
    with pytest.raises(FieldError, match=message) as info:
        CODEC.encode_request("pid_config", good)
    assert "pid_config" in str(info.value)


def test_missing_fields_are_an_error_unless_partial():
    with pytest.raises(FieldError, match=r"missing field\(s\) position\[1\]"):
        CODEC.encode_request("calibration", {"position[0]": 1.0, "position[2]": 1.0})
    report = CODEC.encode_request("calibration", {"position[0]": 1.0}, partial=True)
    assert CODEC.decode_request(report).fields["position[2]"] == 0.0


def test_error_reply_names_server_reason_and_slot():
    report = CODEC.encode_reply("error", {"offending_id": 37, "reason": 3, "field_slot": 6})
    with pytest.raises(DeviceRejected) as info:
        CODEC.decode_reply(report)
    error = info.value
    assert (error.server, error.reason, error.slot, error.field) == (
        "setpoint",
        "out_of_limits",
        6,
        "position[2]",
    )
    assert "setpoint" in str(error) and "out_of_limits" in str(error)


def test_reply_for_another_server_is_malformed():
    report = CODEC.encode_reply("gripper", {"command": 0})
    with pytest.raises(MalformedReport, match="expected a 'status' reply"):
        CODEC.decode_reply(report, expect="status")


def test_spec_errors_name_file_line_and_field():
    text = SPEC_PATH.read_text().replace("id: 37", "id: 36")
    data, locations = parse_yaml(text, "broken.yaml")
    with pytest.raises(ProtocolSpecError, match=r"broken\.yaml:\d+:\d+: servers\.setpoint\.id"):
        parse_spec(data, locations)


def test_missing_spec_lists_the_places_tried(monkeypatch, tmp_path):
    monkeypatch.setenv("ARBORIST_PROTOCOL_SPEC", str(tmp_path / "absent.yaml"))
    with pytest.raises(ProtocolSpecError, match=r"absent\.yaml"):
        find_spec()
    copy = tmp_path / "protocol.yaml"
    copy.write_text(SPEC_PATH.read_text())
    monkeypatch.setenv("ARBORIST_PROTOCOL_SPEC", str(copy))
    assert find_spec() == copy
    assert Codec(load_spec()).ids == CODEC.ids


finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


bounded_speed = st.floats(-1303.0, 1303.0, width=32)


@given(st.lists(finite32, min_size=3, max_size=3), st.lists(bounded_speed, min_size=3, max_size=3))
def test_setpoint_round_trip(positions, speeds):
    fields = {f"position[{j}]": positions[j] for j in range(3)}
    fields.update({f"velocity[{j}]": speeds[j] for j in range(3)}, enable=1)
    assert CODEC.decode_request(CODEC.encode_request("setpoint", fields)).fields == fields


@given(st.lists(finite32, min_size=15, max_size=15))
def test_status_reply_round_trip(values):
    names = [f.name for f in CODEC.spec.servers["status"].reply]
    fields = {name: values[i] for i, name in enumerate(names)}
    decoded = CODEC.decode_reply(CODEC.encode_reply("status", fields), expect="status")
    assert decoded.fields == fields


@given(st.binary(max_size=80))
def test_decode_arbitrary_bytes_never_crashes(data):
    """Fuzz: any bytes decode, or raise a DeviceError subclass; never another exception."""
    for decode in (CODEC.decode_reply, CODEC.decode_request):
        try:
            message = decode(data)
        except DeviceError:
            continue
        assert len(data) == 64 and message.server in CODEC.ids


@given(st.sampled_from(sorted(CODEC.ids)), st.lists(st.floats(width=32), min_size=15, max_size=15))
def test_decode_well_framed_reports_never_crashes(server, values):
    report = struct.pack("<I15f", CODEC.ids[server], *values)
    try:
        message = CODEC.decode_reply(report)
    except DeviceError:
        return
    assert all(math.isfinite(v) for v in message.fields.values())


def _floats(fields: dict) -> dict:
    """JSON has no NaN or infinity; the vectors write them as text."""
    return {
        k: float(v) if isinstance(v, str) and v.lower() in ("nan", "inf", "-inf") else v
        for k, v in fields.items()
    }


def _vectors() -> list[dict]:
    return json.loads(VECTORS.read_text())


HOST_REFUSES = ("not_finite", "out_of_range", "bad_command")
"""Reasons the host codec catches itself (joint limits live in the robot description instead)."""


def _error_reason(reply: bytes) -> str | None:
    try:
        CODEC.decode_reply(reply)
    except DeviceRejected as error:
        return error.reason
    return None


def test_shared_vectors():
    """Encoding each vector's request fields gives its request bytes, or, for a request the
    firmware rejects as not finite / out of range / a bad command, the host refuses it first,
    naming the same field; each reply decodes to its reply fields (or the DeviceRejected an
    error reply describes)."""
    vectors = _vectors()
    assert vectors, "vectors.json is empty"
    for vector in vectors:
        name = vector["name"]
        request = bytes.fromhex(vector["request"])
        reply = bytes.fromhex(vector["reply"])
        fields = vector.get("request_fields") or {}
        well_formed = len(request) == CODEC.report_bytes
        server_id = struct.unpack_from("<I", request)[0] if well_formed else None
        reason = _error_reason(reply)
        if name == "error_out_of_range_calibration_absolute":
            # The absolute mode's 0..ticks_per_rev range depends on the mode: the Robot checks it.
            with pytest.raises(ValueError, match=r"home_offset_ticks\[1\].*not a raw encoder"):
                check_home_offsets(np.array([fields[f"position[{j}]"] for j in range(3)]), ROBOT)
        elif reason in HOST_REFUSES:
            with pytest.raises(FieldError) as refused:
                CODEC.encode_request(server_id, _floats(fields), partial=True)
            with pytest.raises(DeviceRejected) as device:
                CODEC.decode_reply(reply)
            assert f"'{device.value.field}'" in str(refused.value), name
        elif reason == "unknown_server":
            with pytest.raises(FieldError, match="no server"):
                CODEC.encode_request(server_id, fields)
        elif well_formed and server_id in CODEC._name_by_id and server_id != CODEC.error_id:
            encoded = CODEC.encode_request(server_id, _floats(fields), partial=True)
            assert encoded == request, name
        expected = vector["reply_fields"]
        try:
            fields = CODEC.decode_reply(reply).fields
        except DeviceRejected as error:
            fields = {
                "offending_id": error.offending_id,
                "reason": error.code,
                "field_slot": error.slot,
            }
        for key, value in expected.items():
            assert key in fields, f"{name}: no field {key}"
            assert fields[key] == pytest.approx(value, rel=1e-6, abs=1e-6), f"{name}: {key}"
