"""The simulator extension `arborist._firmware`: the firmware core driving the arm's plant model.

Reports are built from the protocol spec (firmware/protocol/protocol.yaml) and the joint limits
and load-cell calibration from the robot description, so no number here is a second copy.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
import yaml
from arborist._firmware import Firmware
from hypothesis import given
from hypothesis import strategies as st

from arborist.robot import RobotDescription

ROOT = Path(__file__).resolve().parents[1]
SPEC = yaml.safe_load((ROOT / "firmware/protocol/protocol.yaml").read_text())
ROBOT_YAML = (ROOT / "arborist/data/rbe3001.yaml").read_text()
ROBOT = RobotDescription.default()
SERVERS = {name: server["id"] for name, server in SPEC["servers"].items()}
REASONS = {name: reason["code"] for name, reason in SPEC["reasons"].items()}
FLAGS = {name: 1 << flag["bit"] for name, flag in SPEC["flags"].items()}
TICKS_PER_RAD = ROBOT.encoder_ticks_per_rev / (2 * math.pi)


def report(server: str, slots: dict[int, float] | None = None) -> bytes:
    values = [0.0] * 15
    for slot, value in (slots or {}).items():
        values[slot] = value
    return struct.pack("<I15f", SERVERS[server], *values)


def decode(reply: bytes) -> tuple[int, list[float]]:
    server_id, *slots = struct.unpack("<I15f", reply)
    return server_id, slots


def setpoint_rad(q_rad: list[float]) -> bytes:
    return report("setpoint", {3 * j: q * TICKS_PER_RAD for j, q in enumerate(q_rad)})


def status(fw: Firmware) -> list[float]:
    server_id, slots = decode(fw.exchange(report("status")))
    assert server_id == SERVERS["status"]
    return slots


def move(fw: Firmware, q_rad: list[float], ms: int) -> None:
    """Command a pose and hold it for `ms`, feeding the watchdog every 50 ms like a host."""
    for _ in range(ms // 50):
        fw.exchange(setpoint_rad(q_rad))
        fw.step(50)


def test_power_up_reads_the_home_pose() -> None:
    fw = Firmware()
    slots = status(fw)
    home_ticks = [q * TICKS_PER_RAD for q in ROBOT.home_rad]
    assert [slots[0], slots[3], slots[6]] == pytest.approx(home_ticks, abs=0.5)
    assert fw.true_state()["q_rad"] == pytest.approx(list(ROBOT.home_rad))
    assert fw.time_ms == 0 and fw.payload_kg == 0.0


def test_wrong_length_gets_the_bad_length_error_reply() -> None:
    fw = Firmware()
    for data in (b"", b"\x24\x00\x00\x00", report("status") + b"\x00", bytearray(10)):
        server_id, slots = decode(fw.exchange(data))
        assert server_id == SPEC["servers"]["error"]["id"]
        assert slots[1] == REASONS["bad_length"] and slots[2] == -1
    with pytest.raises(TypeError, match="bytes"):
        fw.exchange("not bytes")


def test_step_advances_simulated_time() -> None:
    fw = Firmware()
    fw.step(250)
    assert fw.time_ms == 250
    assert fw.true_state()["time_s"] == pytest.approx(0.25)
    assert status(fw)[11] == pytest.approx(0.25)
    with pytest.raises(ValueError, match="ms must be >= 0"):
        fw.step(-1)


def test_the_arm_reaches_a_commanded_pose() -> None:
    fw = Firmware()
    target = [0.4, 1.1, 0.3]
    move(fw, target, 800)
    state = fw.true_state()
    assert state["q_rad"] == pytest.approx(target, abs=0.01)
    assert state["qd_rad_s"] == pytest.approx([0, 0, 0], abs=0.05)
    measured = status(fw)
    assert [measured[0], measured[3], measured[6]] == pytest.approx(
        [q * TICKS_PER_RAD for q in target], abs=7
    )


def test_same_seed_same_run_other_seed_other_noise() -> None:
    def run(seed: int) -> list[bytes]:
        fw = Firmware(seed=seed)
        replies = []
        for _ in range(20):
            fw.step(7)
            replies.append(fw.exchange(report("status")))
        return replies

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_load_cells_weigh_the_payload() -> None:
    """A 0.2 kg payload at the home pose loads the shoulder by m·g·(horizontal reach)."""
    empty, loaded = Firmware(seed=1), Firmware(seed=2)
    loaded.set_payload(0.2)
    for fw in (empty, loaded):
        move(fw, list(ROBOT.home_rad), 1000)
    shoulder, elbow = ROBOT.joints[1], ROBOT.joints[2]
    q2, q3 = ROBOT.home_rad[1], ROBOT.home_rad[2]
    reach_shoulder = shoulder.a_m * math.cos(q2) + elbow.a_m * math.cos(
        q2 + q3 + elbow.theta_offset_rad
    )
    expected_nm = 0.2 * ROBOT.gravity_m_s2 * reach_shoulder
    counts = status(loaded)[5] - status(empty)[5]  # torque[1], averaged over N samples
    measured_nm = counts * shoulder.load_cell.scale_nm_per_count
    assert measured_nm == pytest.approx(expected_nm, abs=0.03)
    assert loaded.payload_kg == 0.2


def test_bad_payload_is_refused_and_changes_nothing() -> None:
    fw = Firmware()
    fw.set_payload(0.1)
    for bad in (-0.1, float("nan"), float("inf"), 50.0):
        with pytest.raises(ValueError, match="mass_kg"):
            fw.set_payload(bad)
    assert fw.payload_kg == 0.1


def test_watchdog_holds_a_silent_arm_and_a_setpoint_releases_it() -> None:
    fw = Firmware()
    fw.exchange(setpoint_rad([0.5, 0.8, 0.0]))
    fw.step(ROBOT.firmware.watchdog_ms - 20)
    assert not int(status(fw)[9]) & FLAGS["watchdog_hold"]
    fw.step(ROBOT.firmware.watchdog_ms + 20)  # silence: the status above fed it once
    held = fw.true_state()["q_rad"]
    assert int(status(fw)[9]) & FLAGS["watchdog_hold"]
    fw.step(300)
    assert fw.true_state()["q_rad"] == pytest.approx(held, abs=0.02)
    fw.exchange(setpoint_rad([0.5, 0.8, 0.0]))
    assert not int(status(fw)[9]) & FLAGS["watchdog_hold"]


def test_gripper_travels_in_its_travel_time() -> None:
    fw = Firmware()
    close = SPEC["servers"]["gripper"]["request"][0]["values"]["close"]
    _, reply = decode(fw.exchange(report("gripper", {0: close})))
    assert reply[:2] == [close, 1.0]
    travel_ms = int(ROBOT.gripper.travel_time_s * 1000)
    fw.step(travel_ms // 2)
    assert fw.true_state()["gripper_opening"] == pytest.approx(0.5, abs=0.01)
    assert int(status(fw)[9]) & FLAGS["gripper_moving"]
    fw.step(travel_ms // 2 + 5)
    assert fw.true_state()["gripper_opening"] == 0.0
    assert not int(status(fw)[9]) & FLAGS["gripper_moving"]


def test_a_users_description_sets_limits_and_plant() -> None:
    wide = ROBOT_YAML.replace("limits_deg: [-90.0, 90.0]", "limits_deg: [-120.0, 120.0]")
    beyond_default = 100 / 180 * math.pi
    fw_default, fw_wide = Firmware(), Firmware(robot_yaml=wide)
    server_id, slots = decode(fw_default.exchange(setpoint_rad([beyond_default, 0.8, 0.0])))
    assert server_id == 99 and slots[1] == REASONS["out_of_limits"] and slots[2] == 0
    server_id, _ = decode(fw_wide.exchange(setpoint_rad([beyond_default, 0.8, 0.0])))
    assert server_id == SERVERS["setpoint"]


def test_a_bad_description_is_a_clear_error() -> None:
    broken = ROBOT_YAML.replace("limits_deg: [-15.0, 135.0]", "limits_deg: [135.0, -15.0]")
    with pytest.raises(ValueError, match=r"joints\[1\]\.limits_deg"):
        Firmware(robot_yaml=broken)
    with pytest.raises(ValueError, match="robot_yaml"):
        Firmware(robot_yaml="name: [unclosed")


@given(st.binary(max_size=100), st.integers(min_value=0, max_value=30))
def test_any_bytes_get_a_reply_and_rejections_change_nothing(data: bytes, warmup: int) -> None:
    fw, twin = Firmware(seed=5), Firmware(seed=5)
    for f in (fw, twin):
        f.step(warmup)
    reply = fw.exchange(data)
    assert len(reply) == 64
    if decode(reply)[0] == 99:
        fw.step(40)
        twin.step(40)
        assert fw.exchange(report("status")) == twin.exchange(report("status"))
        assert fw.true_state() == twin.true_state()


def test_robot_yaml_may_also_name_a_file(tmp_path: Path) -> None:
    wide = tmp_path / "wide.yaml"
    wide.write_text(ROBOT_YAML.replace("limits_deg: [-90.0, 90.0]", "limits_deg: [-120.0, 120.0]"))
    server_id, _ = decode(Firmware(robot_yaml=str(wide)).exchange(setpoint_rad([1.8, 0.8, 0.0])))
    assert server_id == SERVERS["setpoint"]
    with pytest.raises(ValueError, match=r"cannot read .*missing\.yaml"):
        Firmware(robot_yaml=str(tmp_path / "missing.yaml"))


@given(st.integers(min_value=0, max_value=len(ROBOT_YAML) - 1), st.characters())
def test_corrupted_descriptions_load_or_raise_value_error(at: int, char: str) -> None:
    text = ROBOT_YAML[:at] + char + ROBOT_YAML[at + 1 :]
    try:
        fw = Firmware(robot_yaml=text)
    except ValueError as error:
        assert str(error).startswith("robot_yaml")
    else:
        assert len(fw.exchange(report("status"))) == 64
