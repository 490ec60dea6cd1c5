//! The servers and the control tick, driven through 64-byte reports as the host would.

#![allow(clippy::needless_range_loop)]

mod common;

use arborist_core::gravity::holding_torques;
use arborist_core::spec::{
    self, calibration, error, gripper, pid_config, reasons, setpoint, status,
};
use arborist_core::RobotParams;
use common::{decode, firmware, report, Fw};

fn status_of(fw: &mut Fw) -> arborist_core::Report {
    decode(&fw.handle(&report(status::ID, &[])))
}

fn expect_error(reply: &[u8], id: u32, reason: u8, slot: f32) {
    let r = decode(reply);
    assert_eq!(r.id, error::ID);
    assert_eq!(r.slots[error::reply::OFFENDING_ID], id as f32);
    assert_eq!(r.slots[error::reply::REASON], f32::from(reason));
    assert_eq!(r.slots[error::reply::FIELD_SLOT], slot);
}

fn run(fw: &mut Fw, ms: u64) {
    for _ in 0..ms {
        fw.hardware_mut().now_ms += 1;
        fw.tick();
    }
}

#[test]
fn status_at_power_up_reads_the_home_pose() {
    let mut fw = firmware();
    let r = status_of(&mut fw);
    assert_eq!(r.id, status::ID);
    let p = status::reply::POSITION;
    assert_eq!(
        [r.slots[p[0]], r.slots[p[1]], r.slots[p[2]]],
        [0.0, 512.0, 0.0]
    );
    assert_eq!(r.slots[status::reply::TORQUE[1]], 2048.0);
    assert_eq!(
        r.slots[status::reply::FLAGS],
        spec::flags::GRAVITY_COMPENSATION as f32
    );
    assert_eq!(r.slots[status::reply::GRIPPER_OPENING], 1.0);
}

#[test]
fn unknown_ids_and_bad_lengths_are_errors() {
    let mut fw = firmware();
    expect_error(
        &fw.handle(&report(7, &[])),
        7,
        reasons::UNKNOWN_SERVER,
        -1.0,
    );
    expect_error(&fw.handle(&[37, 0, 0, 0, 1]), 37, reasons::BAD_LENGTH, -1.0);
    expect_error(&fw.handle(&[1, 2]), 0, reasons::BAD_LENGTH, -1.0);
    let mut long = report(36, &[]);
    long.push(0);
    expect_error(&fw.handle(&long), 36, reasons::BAD_LENGTH, -1.0);
}

#[test]
fn setpoints_outside_the_joint_limits_are_refused() {
    let mut fw = firmware();
    let p = setpoint::request::POSITION;
    let upper_ticks =
        RobotParams::BUILT_IN.joints[1].upper_rad / RobotParams::BUILT_IN.rad_per_tick();
    let too_far = report(setpoint::ID, &[(p[1], upper_ticks + 1.0)]);
    expect_error(
        &fw.handle(&too_far),
        setpoint::ID,
        reasons::OUT_OF_LIMITS,
        p[1] as f32,
    );
    let nan = report(setpoint::ID, &[(setpoint::request::VELOCITY[2], f32::NAN)]);
    let v2 = setpoint::request::VELOCITY[2] as f32;
    expect_error(&fw.handle(&nan), setpoint::ID, reasons::NOT_FINITE, v2);
    let at_limit = report(setpoint::ID, &[(p[1], upper_ticks)]);
    assert_eq!(decode(&fw.handle(&at_limit)).id, setpoint::ID);
}

#[test]
fn a_setpoint_drives_the_motor_towards_it() {
    let mut fw = firmware();
    let p = setpoint::request::POSITION;
    fw.handle(&report(
        setpoint::ID,
        &[(p[0], 100.0), (p[1], 512.0), (p[2], -50.0)],
    ));
    run(&mut fw, 1);
    let t = fw.hardware().torques_nm;
    assert!(t[0] > 0.0 && t[2] < 0.0, "{t:?}");
}

#[test]
fn gravity_feed_forward_holds_the_links_when_gains_are_zero() {
    let mut fw = firmware();
    let mut slots = vec![(pid_config::request::GRAVITY_COMPENSATION, 1.0)];
    slots.push((pid_config::request::LOAD_CELL_SAMPLES, 4.0));
    slots.push((pid_config::request::WATCHDOG_MS, 200.0));
    fw.handle(&report(pid_config::ID, &slots));
    run(&mut fw, 1);
    let q = fw
        .state()
        .position_ticks
        .map(|t| t * RobotParams::BUILT_IN.rad_per_tick());
    let expected = holding_torques(&RobotParams::BUILT_IN, &q, 0.0);
    let got = fw.hardware().torques_nm;
    for j in 0..3 {
        assert!(
            (got[j] - expected[j]).abs() < 1e-6,
            "{got:?} vs {expected:?}"
        );
    }
    assert!(
        expected[1].abs() > 0.1,
        "the shoulder carries the links at 45 deg"
    );
    slots[0].1 = 0.0;
    fw.handle(&report(pid_config::ID, &slots));
    run(&mut fw, 1);
    assert_eq!(fw.hardware().torques_nm, [0.0; 3]);
}

#[test]
fn pid_config_round_trips_and_checks_ranges() {
    let mut fw = firmware();
    let r = pid_config::request::KP;
    let mut slots: Vec<(usize, f32)> = (0..3).map(|j| (r[j], 10.0 + j as f32)).collect();
    slots.push((pid_config::request::KI[1], 2.5));
    slots.push((pid_config::request::KD[2], 0.25));
    slots.push((pid_config::request::GRAVITY_COMPENSATION, 1.0));
    slots.push((pid_config::request::LOAD_CELL_SAMPLES, 8.0));
    slots.push((pid_config::request::WATCHDOG_MS, 500.0));
    let request = report(pid_config::ID, &slots);
    assert_eq!(
        fw.handle(&request),
        request.as_slice(),
        "the reply is the configuration now in force"
    );
    assert_eq!(fw.state().config.watchdog_ms, 500);

    let mut bad = slots.clone();
    bad.push((
        pid_config::request::KD[0],
        pid_config::request::KD_MAX * 2.0,
    ));
    let kd0 = pid_config::request::KD[0] as f32;
    expect_error(
        &fw.handle(&report(pid_config::ID, &bad)),
        pid_config::ID,
        reasons::OUT_OF_RANGE,
        kd0,
    );
    let mut half = slots.clone();
    half.push((pid_config::request::LOAD_CELL_SAMPLES, 2.5));
    let lcs = pid_config::request::LOAD_CELL_SAMPLES as f32;
    expect_error(
        &fw.handle(&report(pid_config::ID, &half)),
        pid_config::ID,
        reasons::OUT_OF_RANGE,
        lcs,
    );
}

#[test]
fn calibration_makes_the_current_pose_read_zero_without_moving_the_arm() {
    let mut fw = firmware();
    run(&mut fw, 5);
    let before = fw.hardware().torques_nm;
    let now = status_of(&mut fw);
    let p = status::reply::POSITION;
    let c = calibration::request::POSITION;
    let request = report(
        calibration::ID,
        &[
            (c[0], now.slots[p[0]]),
            (c[1], now.slots[p[1]]),
            (c[2], now.slots[p[2]]),
        ],
    );
    let reply = decode(&fw.handle(&request));
    assert_eq!(reply.slots[calibration::reply::HOME_OFFSET[1]], 512.0);
    let after = status_of(&mut fw);
    assert_eq!(
        [after.slots[p[0]], after.slots[p[1]], after.slots[p[2]]],
        [0.0; 3]
    );
    run(&mut fw, 1);
    let t = fw.hardware().torques_nm;
    for j in 0..3 {
        assert!(
            (t[j] - before[j]).abs() < 0.2,
            "joint {j}: {t:?} vs {before:?}"
        );
    }
    // Negative shifts wrap into 0..4096.
    let reply = decode(&fw.handle(&report(calibration::ID, &[(c[0], -10.0)])));
    assert_eq!(reply.slots[calibration::reply::HOME_OFFSET[0]], 4086.0);
}

#[test]
fn watchdog_holds_after_silence_and_a_setpoint_releases_it() {
    let mut fw = firmware();
    let p = setpoint::request::POSITION;
    fw.handle(&report(setpoint::ID, &[(p[0], 300.0), (p[1], 512.0)]));
    run(&mut fw, 150);
    status_of(&mut fw); // the host is alive: the timer restarts
    run(&mut fw, 150);
    assert!(!fw.state().watchdog_hold);
    fw.hardware_mut().raw_ticks[0] = 40; // the arm got as far as 40 ticks
    run(&mut fw, 60);
    assert!(fw.state().watchdog_hold);
    let flags = status_of(&mut fw).slots[status::reply::FLAGS] as u32;
    assert!(flags & spec::flags::WATCHDOG_HOLD != 0);
    let hold = fw.state().setpoint_rad[0] / RobotParams::BUILT_IN.rad_per_tick();
    assert!(
        (hold - 40.0).abs() < 1e-3,
        "held at the pose, not the old target: {hold}"
    );
    fw.handle(&report(setpoint::ID, &[(p[1], 512.0)]));
    assert!(!fw.state().watchdog_hold);
}

#[test]
fn status_averages_the_last_n_load_cell_samples() {
    let mut fw = firmware();
    let mut slots = vec![(pid_config::request::LOAD_CELL_SAMPLES, 4.0)];
    slots.push((pid_config::request::WATCHDOG_MS, 200.0));
    fw.handle(&report(pid_config::ID, &slots));
    for k in 0..10 {
        fw.hardware_mut().counts = [k as f32, 0.0, 100.0 * k as f32];
        run(&mut fw, 1);
    }
    let r = status_of(&mut fw);
    assert_eq!(
        r.slots[status::reply::TORQUE[0]],
        (6.0 + 7.0 + 8.0 + 9.0) / 4.0
    );
    assert_eq!(r.slots[status::reply::TORQUE[2]], 750.0);
}

#[test]
fn gripper_commands_the_servo_and_rejects_unknown_commands() {
    let mut fw = firmware();
    let c = gripper::request::COMMAND;
    let reply = decode(&fw.handle(&report(
        gripper::ID,
        &[(c, gripper::request::COMMAND_CLOSE)],
    )));
    assert_eq!(reply.slots[gripper::reply::COMMAND], 1.0);
    assert!(!fw.hardware().gripper_open);
    let flags = status_of(&mut fw).slots[status::reply::FLAGS] as u32;
    assert!(
        flags & spec::flags::GRIPPER_MOVING != 0,
        "opening 1.0 is not closed yet"
    );
    expect_error(
        &fw.handle(&report(gripper::ID, &[(c, 2.0)])),
        gripper::ID,
        reasons::BAD_COMMAND,
        c as f32,
    );
    expect_error(
        &fw.handle(&report(gripper::ID, &[(c, 0.5)])),
        gripper::ID,
        reasons::BAD_COMMAND,
        c as f32,
    );
}
