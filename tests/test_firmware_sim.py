"""The simulator extension `arborist._firmware`: the firmware core on an emulated board and arm.

The simulated arm powers up uncalibrated at the calibration pose (DH zero) with its magnets at
random angles (per `arm_seed`); it is homed and enabled here as a host does. Reports are built
from the protocol spec (firmware/protocol/protocol.yaml) and the joint limits and load-cell
calibration from the robot description, so no number here is a second copy.
"""

from __future__ import annotations

import math
import statistics
import struct
from pathlib import Path

import pytest
import yaml
from arborist._firmware import Firmware
from hypothesis import given, settings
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


def field(server: str, direction: str, name: str) -> int:
    """The slot of a named field (a joint field's base) in the spec."""
    for f in SPEC["servers"][server][direction]:
        if f["name"] in (name, f"{name}[j]"):
            return f.get("slot", f.get("base"))
    raise KeyError(name)


ENABLE = field("setpoint", "request", "enable")
FLAGS_SLOT = field("status", "reply", "flags")
GRIPPER_COMMAND = field("status", "reply", "gripper_command")


def setpoint_rad(q_rad: list[float], enable: bool = True) -> bytes:
    slots = {3 * j: q * TICKS_PER_RAD for j, q in enumerate(q_rad)}
    slots[ENABLE] = 1.0 if enable else 0.0
    return report("setpoint", slots)


def flags(fw: Firmware) -> int:
    return int(status(fw)[FLAGS_SLOT])


def positions(fw: Firmware) -> list[float]:
    slots = status(fw)
    return [slots[0], slots[3], slots[6]]


def home(fw: Firmware, store: bool = False) -> list[float]:
    """Calibrate at the present pose as `calibrate arm` does: it then reads zero. Returns the
    home offsets the board replied."""
    fw.step(5)
    here = positions(fw)
    mode = SPEC["servers"]["calibration"]["request"][1]["values"]["relative"]
    server_id, slots = decode(
        fw.exchange(report("calibration", {0: here[0], 1: here[1], 2: here[2], 3: mode,
                                           4: 1.0 if store else 0.0}))
    )  # fmt: skip
    assert server_id == SERVERS["calibration"], slots
    assert flags(fw) & FLAGS["calibrated"]
    return slots[:3]


def status(fw: Firmware) -> list[float]:
    server_id, slots = decode(fw.exchange(report("status")))
    assert server_id == SERVERS["status"]
    return slots


def move(fw: Firmware, q_rad: list[float], ms: int) -> None:
    """Command a pose and hold it for `ms`, feeding the watchdog every 50 ms like a host."""
    for _ in range(ms // 50):
        fw.exchange(setpoint_rad(q_rad))
        fw.step(50)


def test_power_up_at_the_calibration_pose_uncalibrated_and_at_stop() -> None:
    fw = Firmware()
    assert fw.true_state()["q_rad"] == [0.0, 0.0, 0.0]  # DH zero: where a team homes the arm
    assert fw.time_ms == 0 and fw.payload_kg == 0.0
    assert not flags(fw) & (FLAGS["calibrated"] | FLAGS["enabled"])
    fw.step(300)
    assert fw.true_state()["q_rad"] == [0.0, 0.0, 0.0], "drives at stop, friction holds the arm"
    server_id, slots = decode(fw.exchange(setpoint_rad([0.2, 0.3, 0.0])))
    assert server_id == 99 and slots[1] == REASONS["not_calibrated"]


def test_each_simulated_arm_has_its_magnets_and_serial() -> None:
    raw = {seed: positions(Firmware(arm_seed=seed)) for seed in (0, 1)}
    assert positions(Firmware(arm_seed=0, seed=9)) == raw[0], "the same arm, another run"
    assert raw[0] != raw[1] and raw[0] != [0.0, 0.0, 0.0]
    assert Firmware(arm_seed=4).serial == Firmware(arm_seed=4, seed=1).serial
    assert Firmware(arm_seed=4).serial != Firmware(arm_seed=5).serial
    assert Firmware().serial.startswith("SIM-") and len(Firmware().serial) == 12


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


def test_a_homed_arm_reaches_a_commanded_pose() -> None:
    fw = Firmware(arm_seed=3)
    home(fw)
    assert positions(fw) == [0.0, 0.0, 0.0]
    target = [0.4, 1.1, 0.3]
    move(fw, target, 800)
    state = fw.true_state()
    assert state["q_rad"] == pytest.approx(target, abs=0.01)
    assert state["qd_rad_s"] == pytest.approx([0, 0, 0], abs=0.05)
    assert positions(fw) == pytest.approx([q * TICKS_PER_RAD for q in target], abs=7)
    assert flags(fw) & FLAGS["enabled"]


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
        home(fw)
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


def test_the_load_cells_read_the_teams_offsets_and_the_noise_can_be_raised() -> None:
    def spread(fw: Firmware) -> float:
        readings = []
        for _ in range(200):
            fw.step(1)
            readings.append(status(fw)[5])
        return statistics.pstdev(readings)

    quiet, noisy = Firmware(), Firmware(load_cell_noise_counts=60.0)
    rest = status(quiet)[2::3][:3]
    gravity_counts = rest[1] - ROBOT.joints[1].load_cell.offset_counts
    assert rest[0] == ROBOT.joints[0].load_cell.offset_counts  # no gravity on the base
    # The shoulder at the calibration pose holds the links: about 0.56 N·m.
    assert gravity_counts * ROBOT.joints[1].load_cell.scale_nm_per_count == pytest.approx(
        0.56, abs=0.02
    )
    assert spread(noisy) > 4 * spread(quiet)
    quiet.set_load_cell_noise_counts([0.0, 0.0, 0.0])
    assert spread(quiet) < 0.5
    for bad in (-1.0, [1.0, float("nan"), 1.0], "loud"):
        with pytest.raises(ValueError, match="load_cell_noise_counts"):
            Firmware(load_cell_noise_counts=bad)


def test_bad_payload_is_refused_and_changes_nothing() -> None:
    fw = Firmware()
    fw.set_payload(0.1)
    for bad in (-0.1, float("nan"), float("inf"), 50.0):
        with pytest.raises(ValueError, match="mass_kg"):
            fw.set_payload(bad)
    assert fw.payload_kg == 0.1


def test_watchdog_holds_a_silent_arm_and_a_setpoint_releases_it() -> None:
    fw = Firmware()
    home(fw)
    fw.exchange(setpoint_rad([0.5, 0.8, 0.0]))
    fw.step(ROBOT.firmware.watchdog_ms - 20)
    assert not flags(fw) & FLAGS["watchdog_hold"]
    fw.step(ROBOT.firmware.watchdog_ms + 20)  # silence: the status above fed it once
    held = fw.true_state()["q_rad"]
    assert flags(fw) & FLAGS["watchdog_hold"]
    fw.step(300)
    assert fw.true_state()["q_rad"] == pytest.approx(held, abs=0.02)
    fw.exchange(setpoint_rad([0.5, 0.8, 0.0]))
    assert not flags(fw) & FLAGS["watchdog_hold"]


def test_a_silent_board_answers_nothing_and_its_watchdog_holds_the_arm() -> None:
    fw = Firmware()
    home(fw)
    move(fw, [0.3, 0.6, 0.2], 600)
    fw.silent = True
    assert fw.exchange(setpoint_rad([-0.5, 0.2, 0.0])) == b""  # lost: the arm does not go
    fw.step(ROBOT.firmware.watchdog_ms + 300)
    assert fw.true_state()["q_rad"] == pytest.approx([0.3, 0.6, 0.2], abs=0.02)
    fw.silent = False
    assert flags(fw) & FLAGS["watchdog_hold"]
    assert Firmware(silent=True).exchange(report("status")) == b""


def test_the_gripper_travels_and_the_board_reports_only_its_command() -> None:
    fw = Firmware()
    close = SPEC["servers"]["gripper"]["request"][0]["values"]["close"]
    _, reply = decode(fw.exchange(report("gripper", {0: close})))
    assert reply[0] == close and reply[1:] == [0.0] * 14  # the command, no opening
    fw.set_gripper_obstruction(0.6)
    fw.step(int(ROBOT.gripper.travel_time_s * 1000) + 50)
    assert fw.true_state()["gripper_opening"] == pytest.approx(0.6)  # the world knows
    assert status(fw)[GRIPPER_COMMAND] == 0.0  # the board only knows what it commanded
    fw.set_gripper_obstruction(0.0)
    fw.step(int(ROBOT.gripper.travel_time_s * 1000) + 50)
    assert fw.true_state()["gripper_opening"] == 0.0
    assert status(fw)[GRIPPER_COMMAND] == 0.0


def test_the_calibration_survives_in_flash() -> None:
    fw = Firmware(arm_seed=7)
    assert fw.flash() == b"\xff" * 32  # a new board: erased
    offsets = home(fw, store=True)
    kept = fw.flash()
    assert kept != b"\xff" * 32
    again = Firmware(arm_seed=7, seed=3, flash=kept)
    assert flags(again) & FLAGS["calibrated"]
    assert positions(again) == pytest.approx([0.0, 0.0, 0.0], abs=0.5)
    _, slots = decode(again.exchange(report("calibration", {3: 0.0})))
    assert slots[:3] == pytest.approx(offsets)
    with pytest.raises(ValueError, match="32 bytes"):
        Firmware(flash=b"\x00" * 5)


def test_a_reversed_motor_turns_its_joint_the_other_way() -> None:
    def drift(**options) -> float:
        fw = Firmware(**options)
        home(fw)
        fw.exchange(setpoint_rad([0.3, 0.0, 0.0]))
        fw.step(60)
        return fw.true_state()["q_rad"][0]

    assert drift() > 0.02
    assert drift(reversed_motor=[0]) < -0.02
    with pytest.raises(ValueError, match="reversed_motor: joints are 0, 1 or 2"):
        Firmware(reversed_motor=[3])


def test_a_reversed_encoder_counts_the_other_way() -> None:
    fw = Firmware(reversed_encoder=[2])
    home(fw)
    fw.exchange(setpoint_rad([0.0, 0.0, 0.3]))
    fw.step(30)
    assert fw.true_state()["q_rad"][2] > 0.01  # the motor turns the elbow up ...
    assert positions(fw)[2] < -5  # ... and its encoder, mounted the other way, counts down


@pytest.mark.parametrize("wiring", [{"reversed_encoder": [2]}, {"reversed_motor": [1]}])
def test_a_reversed_joint_is_stopped_even_while_the_host_streams_setpoints(wiring) -> None:
    """The runaway latch is not released by re-sent setpoints (a host streams them every 10 ms):
    the joint stays stopped near where it tripped, far from its hard stop."""
    fw = Firmware(**wiring)
    home(fw)
    joint = 2 if "reversed_encoder" in wiring else 1
    target = [0.0, 0.0, 0.0]
    target[joint] = 0.4
    start = fw.true_state()["q_rad"][joint]
    for _ in range(300):  # 3 s of a host re-sending the same setpoint
        fw.exchange(setpoint_rad(target))
        fw.step(10)
    assert flags(fw) & FLAGS[f"runaway_stop[{joint}]"]
    assert abs(fw.true_state()["q_rad"][joint] - start) < math.radians(30)
    settled = fw.true_state()["q_rad"][joint]
    for _ in range(100):
        fw.exchange(setpoint_rad(target))
        fw.step(10)
    assert abs(fw.true_state()["q_rad"][joint] - settled) < math.radians(1), "it crept on"


def test_injected_encoder_faults_set_the_flag_and_move_nothing() -> None:
    fw = Firmware()
    home(fw)
    move(fw, [0.2, 0.4, 0.1], 600)
    before = fw.true_state()["q_rad"]
    fw.inject_encoder_fault(1, "parity", 50)
    fw.step(5)
    assert flags(fw) & FLAGS["encoder_fault[1]"]
    fw.step(45)
    assert fw.true_state()["q_rad"] == pytest.approx(before, abs=0.01)
    for kind in ("alarm_high", "alarm_low", "error_flag", "bus"):
        fw.inject_encoder_fault(0, kind, 3)
        fw.step(2)
        assert flags(fw) & FLAGS["encoder_fault[0]"], kind
        fw.step(5)
    with pytest.raises(ValueError, match="encoder fault kind"):
        fw.inject_encoder_fault(0, "smoke", 1)
    with pytest.raises(ValueError, match="joint"):
        fw.inject_encoder_fault(3, "parity", 1)


def test_a_stuck_encoder_reads_the_same_while_the_joint_moves() -> None:
    fw = Firmware(stuck_encoder=[0])
    home(fw)
    fw.exchange(setpoint_rad([0.3, 0.0, 0.0]))
    fw.step(40)
    assert positions(fw)[0] == 0.0
    assert fw.true_state()["q_rad"][0] != 0.0  # the joint moved, its encoder did not tell


def test_a_users_description_sets_limits_and_plant() -> None:
    wide = ROBOT_YAML.replace("limits_deg: [-90.0, 90.0]", "limits_deg: [-120.0, 120.0]")
    wide = wide.replace("end_stops_deg: [-95.0, 95.0]", "end_stops_deg: [-125.0, 125.0]")
    beyond_default = 100 / 180 * math.pi
    fw_default, fw_wide = Firmware(), Firmware(robot_yaml=wide)
    for fw in (fw_default, fw_wide):
        home(fw)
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
    named = tmp_path / "named.yaml"
    named.write_text(ROBOT_YAML.replace("name: rbe3001", "name: my_arm"))
    assert len(Firmware(robot_yaml=str(named)).exchange(report("status"))) == 64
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


FAULT_KINDS = ("parity", "alarm_high", "alarm_low", "error_flag", "bus")
_moves = st.lists(
    st.tuples(
        st.tuples(*[st.floats(j.lower_rad, j.upper_rad) for j in ROBOT.joints]),
        st.none() | st.tuples(st.integers(0, 2), st.sampled_from(FAULT_KINDS), st.integers(1, 40)),
        st.integers(5, 80),
    ),
    min_size=1,
    max_size=25,
)


@settings(max_examples=25, deadline=None)
@given(arm_seed=st.integers(0, 2**32), moves=_moves)
def test_setpoints_inside_the_limits_with_encoder_faults_never_pass_a_limit(arm_seed, moves):
    """Whatever encoder faults come between legal setpoints, no joint leaves its limits."""
    fw = Firmware(seed=arm_seed % 7, arm_seed=arm_seed)
    home(fw)
    for target, fault, ms in moves:
        fw.exchange(setpoint_rad(list(target)))
        if fault is not None:
            fw.inject_encoder_fault(*fault)
        fw.step(ms)
        for q, joint in zip(fw.true_state()["q_rad"], ROBOT.joints, strict=True):
            assert joint.lower_rad - 1e-3 <= q <= joint.upper_rad + 1e-3, (joint.name, q)
