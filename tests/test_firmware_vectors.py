"""The shared protocol vectors (firmware/protocol/vectors.json) through the simulator extension.

Each vector runs on a fresh `arborist._firmware.Firmware(seed=0)`: its encoder faults are injected
(`faults`: [joint, kind, frames]), its setup reports sent, then the request, whose reply must match
byte for byte. The named fields are checked against the bytes
with a decoder built from the protocol spec, so the JSON's fields and bytes say the same thing.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest
import yaml
from arborist._firmware import Firmware

ROOT = Path(__file__).resolve().parents[1]
VECTORS = json.loads((ROOT / "firmware/protocol/vectors.json").read_text())
SPEC = yaml.safe_load((ROOT / "firmware/protocol/protocol.yaml").read_text())
SERVERS_BY_ID = {server["id"]: server for server in SPEC["servers"].values()}


def field_slots(fields: list[dict]) -> dict[str, int]:
    """Field name (joint index expanded) -> slot, from the spec's layout."""
    out = {}
    for field in fields:
        name = field["name"]
        if name.endswith("[j]"):
            for j in range(3):
                out[f"{name[:-3]}[{j}]"] = field["base"] + field["stride"] * j
        else:
            out[name] = field["slot"]
    return out


def as_float(value: float | str) -> float:
    return float(value)  # "nan", "inf" and "-inf" stand for the non-finite values


def same(a: float, b: float) -> bool:
    return (a != a and b != b) or a == b


@pytest.mark.parametrize("vector", VECTORS, ids=[v["name"] for v in VECTORS])
def test_vector_replays_byte_for_byte(vector: dict) -> None:
    fw = Firmware(seed=0)
    for joint, kind, frames in vector.get("faults", []):
        fw.inject_encoder_fault(joint, kind, frames)
    for setup in vector["setup"]:
        assert len(fw.exchange(bytes.fromhex(setup))) == 64
    reply = fw.exchange(bytes.fromhex(vector["request"]))
    assert reply.hex() == vector["reply"]


@pytest.mark.parametrize("vector", VECTORS, ids=[v["name"] for v in VECTORS])
def test_vector_fields_match_its_bytes(vector: dict) -> None:
    for key, direction in (("request", "request"), ("reply", "reply")):
        data = bytes.fromhex(vector[key])
        named = vector[f"{key}_fields"]
        if len(data) != 64:
            assert named == {}
            continue
        server_id, *slots = struct.unpack("<I15f", data)
        server = SERVERS_BY_ID.get(server_id)
        if server is None:
            assert named == {}
            continue
        layout = field_slots(server.get(direction) or [])
        assert set(named) == set(layout)
        for name, value in named.items():
            assert same(slots[layout[name]], as_float(value)), (vector["name"], name)


def test_vectors_cover_every_reason_and_server() -> None:
    reasons = {
        struct.unpack("<I15f", bytes.fromhex(v["reply"]))[2]
        for v in VECTORS
        if v["reply"].startswith("63000000")
    }
    assert reasons == {float(r["code"]) for r in SPEC["reasons"].values()}
    replied = {struct.unpack("<I", bytes.fromhex(v["reply"])[:4])[0] for v in VECTORS}
    assert replied == {server["id"] for server in SPEC["servers"].values()}
