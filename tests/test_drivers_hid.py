"""The HID transport and the hid Robot against a fake `hid` module (no board needed)."""

from __future__ import annotations

import collections
import threading
import time

import numpy as np
import pytest

from arborist.drivers import (
    DeviceDisconnected,
    DeviceNotFound,
    DeviceRejected,
    DeviceTimeout,
    NotCalibrated,
    PermissionDenied,
    connect,
    list_hid_devices,
)
from arborist.drivers.codec import CODEC
from arborist.drivers.hid_transport import HidTransport
from arborist.robot import RobotDescription

VID, PID = CODEC.spec.vid, CODEC.spec.pid
ROBOT = RobotDescription.default()


class FakeBoard:
    """Answers requests like the firmware: state replies echo the last setpoint as position."""

    def __init__(self, serial="0123456789AB"):
        self.serial = serial
        self.calibrated = True
        self.home = np.zeros(3)
        self.position_ticks = np.zeros(3)
        self.config: dict[str, float] = {}
        self.writes: list[bytes] = []
        self.pending: collections.deque[bytes] = collections.deque()
        self.silent = False
        self.unplugged = False
        self.write_result: int | None = None
        self.reject_setpoints = False
        self.lock = threading.Lock()

    def state_reply(self, server: str) -> bytes:
        fields = {f.name: 0.0 for f in CODEC.spec.servers[server].reply}
        for j in range(3):
            fields[f"position[{j}]"] = self.position_ticks[j]
            fields[f"torque[{j}]"] = ROBOT.joints[j].load_cell.offset_counts + 100.0
        fields["flags"] = float(self.calibrated << CODEC.spec.flags["calibrated"])
        return CODEC.encode_reply(server, fields)

    def handle(self, report: bytes) -> bytes:
        message = CODEC.decode_request(report)
        if message.server == "setpoint" and self.reject_setpoints:
            code = CODEC.spec.reasons["out_of_limits"][0]
            return CODEC.encode_reply(
                "error", {"offending_id": message.id, "reason": code, "field_slot": 0}
            )
        if message.server == "setpoint":
            self.position_ticks = np.array([message.fields[f"position[{j}]"] for j in range(3)])
        if message.server in ("status", "setpoint"):
            return self.state_reply(message.server)
        if message.server == "pid_config":
            self.config = message.fields
            return CODEC.encode_reply("pid_config", message.fields)
        if message.server == "gripper":
            return CODEC.encode_reply("gripper", {"command": message.fields["command"]})
        f = message.fields
        shift = np.array([f[f"position[{j}]"] for j in range(3)])
        mode = int(f["mode"])
        if mode == 0:  # relative: the present pose reads as the given positions
            self.home, self.position_ticks = self.home + shift, self.position_ticks - shift
        elif mode == 1:
            self.home = shift
        self.calibrated = mode != 2
        reply = {f"home_offset[{j}]": self.home[j] for j in range(3)}
        return CODEC.encode_reply(
            "calibration", {**reply, "calibrated": float(self.calibrated), "stored": f["store"]}
        )


class FakeDevice:
    def __init__(self, module: FakeHid):
        self.module = module
        self.board = module.board
        self.nonblocking = None
        self.closed = False

    def open(self, vid, pid):
        self._check_open()

    def open_path(self, path):
        self.module.opened_path = path
        self._check_open()
        if path not in self.module.boards:
            raise OSError("open failed")
        self.board = self.module.boards[path]

    def _check_open(self):
        if not self.module.present or self.module.denied:
            raise OSError("open failed")

    def set_nonblocking(self, value):
        self.nonblocking = value
        return 0

    def write(self, data):
        board = self.board
        if board.unplugged:
            raise OSError("write error")
        if board.write_result is not None:
            return board.write_result
        data = bytes(data)
        with board.lock:
            board.writes.append(data)
            if not board.silent:
                board.pending.append(board.handle(data[1:]))
        return len(data)

    def read(self, max_length, timeout_ms=0):
        board = self.board
        if board.unplugged:
            raise OSError("read error")
        with board.lock:
            if board.pending:
                return list(board.pending.popleft()[:max_length])
        if timeout_ms > 0:
            time.sleep(min(timeout_ms, 2) / 1000.0)
        return []

    def close(self):
        self.closed = True


class FakeHid:
    """Stands in for the hidapi module: enumerate() and device(); `serials` plugs in one board
    per serial number (at paths fake-hidraw0, 1, ...)."""

    def __init__(self, present=True, denied=False, serials=("0001",)):
        self.boards = {
            f"fake-hidraw{i}".encode(): FakeBoard(serial) for i, serial in enumerate(serials)
        }
        self.board = next(iter(self.boards.values()))
        self.present = present
        self.denied = denied
        self.opened_path = None

    def enumerate(self, vid=0, pid=0):
        if not self.present or (vid, pid) != (VID, PID):
            return []
        return [
            {
                "path": path,
                "vendor_id": VID,
                "product_id": PID,
                "serial_number": board.serial,
                "product_string": "arborist arm",
            }
            for path, board in self.boards.items()
        ]

    def device(self):
        return FakeDevice(self)


def transport(fake: FakeHid, **kw) -> HidTransport:
    return HidTransport(VID, PID, hid_module=fake, error_id=CODEC.error_id, **kw)


def test_write_prepends_the_report_id_byte():
    fake = FakeHid()
    link = transport(fake)
    request = CODEC.encode_request("status")
    reply = link.exchange(request)
    assert fake.board.writes == [b"\x00" + request]
    assert CODEC.decode_reply(reply, expect="status").server == "status"


def test_opens_nonblocking_so_draining_never_blocks():
    fake = FakeHid()
    link = transport(fake)
    assert link._device.nonblocking is True


def test_stale_reports_are_drained_before_an_exchange():
    fake = FakeHid()
    link = transport(fake)
    stale = CODEC.encode_reply("gripper", {"command": 1})
    fake.board.pending.extend([stale, fake.board.state_reply("status")])
    reply = link.exchange(CODEC.encode_request("status"))
    assert CODEC.decode_reply(reply, expect="status")
    assert link.drained == 2 and not fake.board.pending


def test_silent_device_times_out():
    fake = FakeHid()
    link = transport(fake, timeout_ms=20)
    fake.board.silent = True
    started = time.monotonic()
    with pytest.raises(DeviceTimeout, match="within 20 ms"):
        link.exchange(CODEC.encode_request("status"))
    assert time.monotonic() - started < 0.5


@pytest.mark.parametrize("how", ["raise", "minus_one"])
def test_unplug_mid_run_is_device_disconnected(how):
    fake = FakeHid()
    link = transport(fake)
    link.exchange(CODEC.encode_request("status"))
    if how == "raise":
        fake.board.unplugged = True
    else:
        fake.board.write_result = -1
    with pytest.raises(DeviceDisconnected, match="unplugged"):
        link.exchange(CODEC.encode_request("status"))


def test_permission_error_points_to_the_udev_rule():
    with pytest.raises(PermissionDenied, match=r"docs/udev/99-arborist\.rules") as info:
        transport(FakeHid(denied=True))
    assert "docs/hardware.md" in str(info.value)


def test_absent_device_is_not_found():
    with pytest.raises(DeviceNotFound, match="3742:0007"):
        transport(FakeHid(present=False))


def test_open_by_path():
    fake = FakeHid()
    transport(fake, path="fake-hidraw0")
    assert fake.opened_path == b"fake-hidraw0"


def test_list_devices_uses_the_spec_ids():
    assert [d["serial_number"] for d in list_hid_devices(FakeHid())] == ["0001"]


def test_hid_robot_polls_in_the_background_and_sends_setpoints():
    fake = FakeHid()
    with connect("hid", hid_module=fake, rate_hz=400) as robot:
        assert fake.board.config["kp[0]"] == ROBOT.joints[0].gains.kp  # configured on connect
        writes_before = len(fake.board.writes)
        time.sleep(0.1)
        polls = len(fake.board.writes) - writes_before
        assert polls >= 20, f"only {polls} polls in 0.1 s"
        target = np.array([0.2, 0.5, -0.3])
        robot.move_joints(target)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline and not np.allclose(robot.status().q, target, atol=1e-3):
            time.sleep(0.005)
        status = robot.status()
        np.testing.assert_allclose(status.q, target, atol=1e-3)
        np.testing.assert_allclose(
            status.torque, [100 * j.load_cell.scale_nm_per_count for j in ROBOT.joints]
        )
        assert robot.plant is None and robot.kind == "hid"


def test_status_never_blocks_on_a_slow_device():
    fake = FakeHid()
    with connect("hid", hid_module=fake, timeout_s=3.0) as robot:
        fake.board.silent = True
        started = time.monotonic()
        for _ in range(100):
            robot.status()
        assert time.monotonic() - started < 1.5  # one call that waited for the board: 3 s


def test_hid_robot_reports_an_unplug_to_the_caller():
    fake = FakeHid()
    robot = connect("hid", hid_module=fake)
    fake.board.unplugged = True
    with pytest.raises(DeviceDisconnected):
        for _ in range(200):
            robot.sleep(0.01)
            robot.status()
    assert robot.stop() is False
    robot.close()


def test_a_setpoint_the_board_rejects_is_raised_by_the_next_call():
    fake = FakeHid()
    with connect("hid", hid_module=fake) as robot:
        fake.board.reject_setpoints = True
        robot.move_joints([0.1, 0.5, 0.0])  # returns at once; the thread sends it
        with pytest.raises(DeviceRejected, match="out_of_limits") as info:
            for _ in range(100):
                robot.sleep(0.005)
        assert info.value.field == "position[0]"
        fake.board.reject_setpoints = False
        robot.sleep(0.02)  # the fault was reported once; the link goes on
        assert robot.stop() is True


def test_connect_sends_the_descriptions_polarity_and_the_payload_slot(tmp_path):
    from arborist.drivers.description_file import user_copy, write_fields

    fake = FakeHid()
    with connect("hid", hid_module=fake) as robot:
        assert fake.board.config["polarity_mask"] == 0
        robot.set_payload(0.25)
        assert fake.board.config["payload_kg"] == pytest.approx(0.25)
    arm = user_copy(tmp_path / "arm.yaml")
    write_fields(arm, {("joints", 1, "motor_polarity"): -1, ("joints", 2, "encoder_polarity"): -1})
    with connect("hid", robot=arm, hid_module=fake):
        assert fake.board.config["polarity_mask"] == (1 << 1) | (1 << (3 + 2))


def test_an_uncalibrated_board_is_never_enabled_by_the_host():
    fake = FakeHid()
    fake.board.calibrated = False
    with connect("hid", hid_module=fake) as robot:
        with pytest.raises(NotCalibrated):
            robot.move_joints(ROBOT.home_rad)
        assert robot.stop()  # holds by putting the drives at stop
    sent = [CODEC.decode_request(w[1:]) for w in fake.board.writes if w[1] == 37]
    assert sent and all(m.fields["enable"] == 0 for m in sent)
