"""The wire-protocol robot (DeviceRobot) over its links, against a small fake firmware.

The fake answers like the firmware (state replies, config echo, calibration, error replies) with a
first-order plant, so the lockstep and wall-clock links, the checks on replies and telemetry are
tested without the Rust extension; tests/test_drivers_sim.py runs the real one.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

import arborist.drivers.sim_transport as sim_transport
from arborist.drivers import DeviceRejected, MalformedReport, TelemetryRecorder, connect
from arborist.drivers.codec import CODEC
from arborist.robot import RobotDescription

ROBOT = RobotDescription.default()
TICKS = 1.0 / ROBOT.rad_per_tick


class FakeFirmware:
    """Firmware(seed, robot_yaml) look-alike: joints approach the setpoint with a 20 ms lag."""

    serial = "FAKE-0001"

    def __init__(self, seed=0, robot_yaml=None, calibrated=True, **options):
        self.time_ms = 0
        self.calibrated = calibrated
        self.q_ticks = np.asarray(ROBOT.home_rad) * TICKS
        self.target = self.q_ticks.copy()
        self.home = np.zeros(3)
        self.payload_kg = 0.0
        self.exchanges = []
        self.corrupt_next = None

    def step(self, ms):
        for _ in range(ms):
            self.q_ticks = self.q_ticks + (self.target - self.q_ticks) * (1 - np.exp(-1 / 20))
            self.time_ms += 1

    def set_payload(self, kg):
        self.payload_kg = kg

    def flash(self):
        return b"calibrated" if self.calibrated else b""

    def true_state(self):
        return {
            "q_rad": self.q_ticks / TICKS,
            "qd_rad_s": np.zeros(3),
            "time_s": 0.0,
            "gripper_opening": 1.0,
        }

    def state(self, server):
        fields = {f.name: 0.0 for f in CODEC.spec.servers[server].reply}
        for j in range(3):
            fields[f"position[{j}]"] = self.q_ticks[j]
            fields[f"torque[{j}]"] = 2048.0
        fields["uptime"] = self.time_ms / 1000
        fields["flags"] = float(self.calibrated << CODEC.spec.flags["calibrated"])
        return CODEC.encode_reply(server, fields)

    def reject(self, server, reason, slot):
        code = CODEC.spec.reasons[reason][0]
        return CODEC.encode_reply(
            "error", {"offending_id": CODEC.ids[server], "reason": code, "field_slot": slot}
        )

    def exchange(self, report):
        if self.corrupt_next is not None:
            reply, self.corrupt_next = self.corrupt_next, None
            return reply
        message = CODEC.decode_request(report)
        self.exchanges.append((self.time_ms, message.server))
        f = message.fields
        if message.server == "setpoint":
            target = np.array([f[f"position[{j}]"] for j in range(3)])
            for j, joint in enumerate(ROBOT.joints):
                if not joint.lower_rad * TICKS <= target[j] <= joint.upper_rad * TICKS:
                    return self.reject("setpoint", "out_of_limits", 3 * j)
            self.target = target
        if message.server in ("status", "setpoint"):
            return self.state(message.server)
        if message.server == "calibration":
            shift = np.array([f[f"position[{j}]"] for j in range(3)])
            self.home += shift
            self.q_ticks -= shift
            self.target -= shift
            self.calibrated = True
            reply = {f"home_offset[{j}]": self.home[j] for j in range(3)}
            return CODEC.encode_reply(
                "calibration", {**reply, "calibrated": 1, "stored": f["store"]}
            )
        if message.server == "gripper":
            return CODEC.encode_reply("gripper", {"command": f["command"]})
        return CODEC.encode_reply("pid_config", f)


@pytest.fixture
def fake(monkeypatch):
    boards = []

    def load(seed=0, robot_yaml=None, **options):
        boards.append(FakeFirmware(seed, robot_yaml))
        return boards[-1]

    monkeypatch.setattr(sim_transport, "load_firmware", load)
    return boards


def test_lockstep_sleep_steps_simulated_time_and_polls(fake):
    with connect("sim", poll_ms=5) as robot:
        board = fake[0]
        assert [s for _, s in board.exchanges[:2]] == ["status", "pid_config"]
        robot.move_joints([0.1, 0.5, 0.2])
        started = time.monotonic()
        robot.sleep(2.0)
        assert time.monotonic() - started < 1.0  # faster than real time
        assert robot.now() == pytest.approx(2.0)
        polls = [t for t, s in board.exchanges if s == "status"]
        assert np.all(np.diff(polls[-100:]) == 5)  # a poll every 5 ms keeps the watchdog fed
        np.testing.assert_allclose(robot.status().q, [0.1, 0.5, 0.2], atol=1e-4)


def test_firmware_rejection_surfaces_as_device_rejected(fake):
    with connect("sim") as robot:
        board = fake[0]
        board.corrupt_next = board.reject("setpoint", "out_of_limits", 3)
        with pytest.raises(DeviceRejected) as info:
            robot.move_joints([0.0, 0.5, 0.0])
        assert (info.value.server, info.value.field) == ("setpoint", "position[1]")


def test_a_reply_to_another_server_is_refused(fake):
    with connect("sim") as robot:
        fake[0].corrupt_next = CODEC.encode_reply("gripper", {"command": 0})
        with pytest.raises(MalformedReport, match="expected a 'status' reply, got 'gripper'"):
            robot.status()


@pytest.mark.parametrize("flags", [-1.0, 2.5, 2.0**32])
def test_a_status_whose_flags_are_not_a_bitfield_is_refused(fake, flags):
    with connect("sim") as robot:
        fields = {f.name: 0.0 for f in CODEC.spec.servers["status"].reply}
        fake[0].corrupt_next = CODEC.encode_reply("status", {**fields, "flags": flags})
        with pytest.raises(MalformedReport, match=f"flags slot holds {flags!r}, not a bitfield"):
            robot.status()


def test_config_echo_is_checked(fake):
    with connect("sim") as robot:
        fields = {f.name: 1.0 for f in CODEC.spec.servers["pid_config"].reply}
        fields.update(watchdog_ms=200, load_cell_samples=16, feedforward_ttl_ms=100)
        fake[0].corrupt_next = CODEC.encode_reply("pid_config", fields)
        with pytest.raises(MalformedReport, match="does not echo"):
            robot.set_gains(5.0, 1.0, 0.5)
        assert robot.kp[0] == ROBOT.joints[0].gains.kp  # not changed on failure


def test_calibrate_sends_the_present_pose(fake):
    with connect("sim") as robot:
        before = robot.status().q
        offsets = robot.calibrate()
        np.testing.assert_allclose(offsets, before * TICKS, atol=1e-3)
        np.testing.assert_allclose(robot.status().q, 0.0, atol=1e-6)
        robot.sleep(0.2)
        np.testing.assert_allclose(robot.status().q, 0.0, atol=1e-6)


def test_gripper_and_telemetry(fake, tmp_path):
    recorder = TelemetryRecorder()
    with connect("sim", telemetry=recorder) as robot:
        robot.close_gripper()
        robot.move_joints([0.0, 0.3, 0.0])
        robot.sleep(0.1)
    data = recorder.telemetry()
    assert len(data) >= 20
    np.testing.assert_allclose(data.setpoint_rad[-1], [0.0, 0.3, 0.0])
    assert fake[0].exchanges[-3][1] == "status"


def test_realtime_follows_the_wall_clock_with_a_poller_thread(fake):
    with connect("sim", realtime=True, rate_hz=400) as robot:
        robot.move_joints([0.2, 0.4, 0.0])
        robot.sleep(0.3)
        board = fake[0]
        assert 250 <= board.time_ms <= 450
        polls = sum(1 for _, s in board.exchanges if s == "status")
        assert polls >= 60, f"{polls} polls in 0.3 s"  # >= 200 Hz
        np.testing.assert_allclose(robot.status().q, [0.2, 0.4, 0.0], atol=1e-2)
        assert robot.now() == pytest.approx(0.3, abs=0.1)


def test_many_short_sleeps_add_up(fake):
    with connect("sim") as robot:
        for _ in range(10):
            robot.sleep(0.0004)
        assert robot.now() == pytest.approx(0.004)
        for _ in range(8):
            robot.sleep(0.0125)
        assert robot.now() == pytest.approx(0.104)


class GarbageFirmware(FakeFirmware):
    """Answers status polls with whatever bytes the test gives it."""

    garbage = b""

    def exchange(self, report):
        if CODEC.decode_request(report).server == "status" and self.exchanges:
            return self.garbage
        self.exchanges.append((self.time_ms, CODEC.decode_request(report).server))
        return super().exchange(report)


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from arborist.drivers import DeviceError, Status  # noqa: E402


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=200)
@given(
    st.one_of(
        st.binary(max_size=80),
        st.builds(
            lambda server, tail: CODEC.ids[server].to_bytes(4, "little") + tail,
            st.sampled_from(sorted(CODEC.ids)),
            st.binary(min_size=60, max_size=60),
        ),
    )
)
def test_fuzz_replies_give_a_status_or_a_device_error(monkeypatch, data):
    """Whatever bytes come back, status() returns a finite Status or raises a DeviceError."""
    monkeypatch.setattr(sim_transport, "load_firmware", GarbageFirmware)
    robot = connect("sim", configure_on_connect=False)
    robot.link.transport.firmware.garbage = data
    try:
        status = robot.status()
    except DeviceError:
        return
    assert isinstance(status, Status) and np.isfinite(status.q).all()
