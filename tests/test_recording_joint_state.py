"""/arm/joint_state in CDR: what is encoded decodes the same, bad messages are named, and
recordings of the JSON format before it still read."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from arborist.drivers.status import Status
from arborist.recording import channels as ch
from arborist.recording import joint_state
from arborist.recording.reader import RecordingError, load_run

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
vec3 = st.lists(floats, min_size=3, max_size=3).map(np.array)


def _status(q, qd, torque, time_s, opening, flags) -> Status:
    return Status(
        q=q, qd=qd, torque=torque, time_s=time_s, gripper_opening=opening, flags=flags,
        watchdog_hold=False,
    )  # fmt: skip


def _same(a, b) -> bool:
    return np.array_equal(np.asarray(a, float), np.asarray(b, float), equal_nan=True)


@given(
    vec3, vec3, vec3, st.one_of(st.none(), vec3), floats, floats,
    st.integers(min_value=0, max_value=2**32 - 1),
)  # fmt: skip
def test_a_joint_state_decodes_to_what_was_encoded(q, qd, torque, setpoint, t, opening, flags):
    data = joint_state.encode(setpoint, _status(q, qd, torque, t, opening, flags))
    assert len(data) == joint_state.SIZE == 120
    (state,) = joint_state.decode([data])
    assert _same(state["t_s"], t) and _same(state["gripper_opening"], opening)
    assert _same(state["q_rad"], q) and _same(state["qd_rad_s"], qd)
    assert _same(state["torque_nm"], torque) and int(state["flags"]) == flags
    assert _same(state["setpoint_rad"], [math.nan] * 3 if setpoint is None else setpoint)
    row = joint_state.telemetry_table(joint_state.decode([data]))[0]
    assert _same(row[1:4], state["setpoint_rad"]) and _same(row[4:7], q)  # COLUMNS order


def test_the_ros2_decoder_reads_the_definition_as_the_layout_says():
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=1, name=joint_state.SCHEMA_NAME, encoding="ros2msg",
                    data=joint_state.DEFINITION.encode())  # fmt: skip
    decode = DecoderFactory().decoder_for("cdr", schema)
    status = _status(np.array([0.1, -0.2, 0.3]), np.ones(3), np.array([1.5, 0, -2]), 2.25, 0.4, 9)
    message = decode(joint_state.encode(np.array([0.5, 0.6, 0.7]), status))
    assert message.t_s == 2.25 and message.flags == 9 and message.gripper_opening == 0.4
    assert list(message.q_rad) == [0.1, -0.2, 0.3] and list(message.torque_nm) == [1.5, 0, -2]
    assert list(message.setpoint_rad) == [0.5, 0.6, 0.7] and list(message.qd_rad_s) == [1, 1, 1]


SHORT = b"\x00\x01\x00\x00" + bytes(100)
BIG_ENDIAN = b"\x00\x00\x00\x00" + bytes(116)  # CDR_BE: not what arborist writes


@pytest.mark.parametrize(
    ("data", "problem"),
    [
        (SHORT, "expected 120 bytes of CDR, got 104"),
        (BIG_ENDIAN, r"expected little-endian CDR \(header 00 01 00 00\), got header 00 00 00 00"),
    ],
)
def test_a_bad_cdr_message_is_named_by_its_number(data, problem):
    good = joint_state.encode(None, _status(np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 1.0, 0))
    with pytest.raises(ValueError, match=f"message 2: {problem}"):
        joint_state.decode([good, data])


def _recording(path: Path, joint_states: list[bytes], encoding: str = "cdr") -> Path:
    """A recording written by the `mcap` library: inputs and joint states only."""
    from mcap.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        inputs = writer.register_schema(
            ch.INPUTS.schema_name, "jsonschema", ch.INPUTS.schema_bytes()
        )
        channel = writer.register_channel(ch.INPUTS.topic, "json", inputs)
        document = {"format": ch.FORMAT, "version": 1, "mission": "m", "device": "sim", "seed": 0,
                    "files": {}}  # fmt: skip
        writer.add_message(channel, 0, json.dumps(document).encode(), 0)
        if encoding == "json":
            schema = writer.register_schema("arborist.JointState", "jsonschema", b"{}")
        else:
            schema = writer.register_schema(joint_state.SCHEMA_NAME, "ros2msg", b"")
        channel = writer.register_channel(ch.JOINT_STATE.topic, encoding, schema)
        for k, data in enumerate(joint_states):
            writer.add_message(channel, k * 5_000_000, data, k * 5_000_000)
        writer.finish()
    return path


def test_a_recording_with_a_bad_joint_state_is_a_recording_error(tmp_path):
    good = joint_state.encode(None, _status(np.zeros(3), np.zeros(3), np.zeros(3), 0.0, 1.0, 0))
    path = _recording(tmp_path / "bad.mcap", [good, good, good[:-1]])
    with pytest.raises(RecordingError, match=r"bad\.mcap: /arm/joint_state message 3: expected"):
        load_run(path)
    path = _recording(tmp_path / "foreign.mcap", [b"\x08\x01"], encoding="protobuf")
    with pytest.raises(RecordingError, match="/arm/joint_state is 'protobuf', not CDR or JSON"):
        load_run(path)


def test_a_recording_of_format_1_with_json_joint_states_still_reads(tmp_path):
    states = [
        {"t_s": 0.0, "q_rad": [0.0, 0.1, 0.2], "qd_rad_s": [0, 0, 0], "torque_nm": [0.5, 0, 0],
         "setpoint_rad": None, "gripper_opening": 1.0, "flags": 2},
        {"t_s": 0.005, "q_rad": [0.01, 0.1, 0.2], "qd_rad_s": [2, 0, 0], "torque_nm": [0.4, 0, 0],
         "setpoint_rad": [0.3, 0.1, 0.2], "gripper_opening": 0.5, "flags": 3},
    ]  # fmt: skip
    path = _recording(tmp_path / "old.mcap", [json.dumps(s).encode() for s in states], "json")
    telemetry = load_run(path).telemetry
    assert telemetry.time_s.tolist() == [0.0, 0.005]
    assert telemetry.q_rad[1].tolist() == [0.01, 0.1, 0.2] and telemetry.flags.tolist() == [2, 3]
    assert np.isnan(telemetry.setpoint_rad[0]).all() and telemetry.setpoint_rad[1][0] == 0.3
    assert telemetry.gripper_opening.tolist() == [1.0, 0.5]


class _Log:
    """Stands in for the McapLog: keeps what is logged."""

    def __init__(self):
        self.logged: list[tuple[int, bytes]] = []

    def add_many(self, spec, messages):
        assert spec is ch.JOINT_STATE
        self.logged.extend(messages)


def _at(t: float, q0: float) -> Status:
    return _status(np.array([q0, 0, 0]), np.zeros(3), np.zeros(3), t, 1.0, 0)


def test_the_hook_logs_the_last_exchange_of_each_instant_and_nothing_after_close():
    from arborist.recording.recorder import JointStateHook

    log = _Log()
    hook = JointStateHook(log)
    hook.record(None, _at(0.0, 0.1))
    hook.record(np.ones(3), _at(0.005, 0.2))  # the poll, then a skill's read at the same instant
    hook.record(np.full(3, 2.0), _at(0.005, 0.2))
    assert hook.last_status.time_s == 0.005 and not log.logged  # nothing before a flush
    hook.flush()
    states = joint_state.decode([data for _, data in log.logged])
    assert [stamp for stamp, _ in log.logged] == [0, 5_000_000]
    assert states["setpoint_rad"][1].tolist() == [2.0, 2.0, 2.0]  # the newest setpoint
    hook.record(None, _at(0.01, 0.3))
    hook.close()
    hook.record(None, _at(0.015, 0.4))  # a poller thread's late exchange
    hook.flush()
    assert [stamp for stamp, _ in log.logged] == [0, 5_000_000, 10_000_000]


def test_exchanges_recorded_from_a_poller_thread_are_logged_once_each():
    import threading

    from arborist.recording.recorder import JointStateHook

    log = _Log()
    hook = JointStateHook(log)
    count = 20_000

    def poller():
        for k in range(count):
            hook.record(None, _at(k * 0.005, 0.0))

    thread = threading.Thread(target=poller)
    thread.start()
    while thread.is_alive():
        hook.flush()
    hook.flush()
    stamps = [stamp for stamp, _ in log.logged]
    assert len(stamps) == count and stamps == sorted(set(stamps))


def test_without_flushes_the_hook_logs_by_itself_every_batch_of_rows():
    from arborist.drivers.telemetry import BATCH_ROWS
    from arborist.recording.recorder import JointStateHook

    log = _Log()
    hook = JointStateHook(log)
    for k in range(3 * BATCH_ROWS + 5):  # nobody ticks: no flush() from the run
        hook.record(None, _at(k * 0.005, 0.0))
    assert len(log.logged) == 3 * BATCH_ROWS  # what stays pending is under a batch
    hook.flush()
    assert len(log.logged) == 3 * BATCH_ROWS + 5
