//! The servers and the control tick, driven through 64-byte reports as the host would, on
//! chip-level fake hardware (encoder frames, servo pulses, ADC counts, a flash page).

#![allow(clippy::needless_range_loop)]

mod common;

use arborist_core::drivers::encoder::EncoderFault;
use arborist_core::model::gravity_commands;
use arborist_core::spec::{
    self, calibration, error, flags, gripper, pid_config, reasons, setpoint, status,
};
use arborist_core::storage::CalibrationRecord;
use arborist_core::{Firmware, RobotParams};
use common::{
    calibrate_here, config, decode, enabled_setpoint, firmware, power_up, report, run, Fw,
    POWER_UP_RAW,
};

const STOP: [f32; 3] = [1500.0; 3];

fn status_of(fw: &mut Fw) -> arborist_core::Report {
    decode(&fw.handle(&report(status::ID, &[])))
}

fn flags_of(fw: &mut Fw) -> u32 {
    status_of(fw).slots[status::reply::FLAGS] as u32
}

fn expect_error(reply: &[u8], id: u32, reason: u8, slot: f32) {
    let r = decode(reply);
    assert_eq!(r.id, error::ID, "expected an error reply, got {r:?}");
    assert_eq!(r.slots[error::reply::OFFENDING_ID], id as f32);
    assert_eq!(r.slots[error::reply::REASON], f32::from(reason));
    assert_eq!(r.slots[error::reply::FIELD_SLOT], slot);
}

fn pulses(fw: &Fw) -> [f32; 3] {
    fw.hardware().joint_pulses_us
}

/// Calibrated at the power-up pose and enabled, holding it.
fn enabled_here() -> Fw {
    let mut fw = firmware();
    calibrate_here(&mut fw);
    let reply = decode(&fw.handle(&enabled_setpoint([0.0; 3], [0.0; 3])));
    assert_eq!(reply.id, setpoint::ID);
    fw
}

fn no_gains(with: &[(usize, f32)]) -> Vec<u8> {
    use pid_config::request as r;
    let mut slots: Vec<(usize, f32)> = (0..3)
        .flat_map(|j| [(r::KP[j], 0.0), (r::KI[j], 0.0), (r::KD[j], 0.0)])
        .collect();
    slots.extend_from_slice(with);
    config(&slots)
}

#[test]
fn status_at_power_up_reads_the_raw_pose_with_every_output_at_stop() {
    let mut fw = firmware();
    let r = status_of(&mut fw);
    assert_eq!(r.id, status::ID);
    let p = status::reply::POSITION;
    let raw = POWER_UP_RAW.map(|t| {
        let t = f32::from(t);
        if t >= 2048.0 {
            t - 4096.0
        } else {
            t
        }
    });
    assert_eq!([r.slots[p[0]], r.slots[p[1]], r.slots[p[2]]], raw);
    assert_eq!(
        r.slots[status::reply::FLAGS],
        flags::GRAVITY_COMPENSATION as f32
    );
    assert_eq!(r.slots[status::reply::GRIPPER_COMMAND], 1.0);
    assert_eq!(pulses(&fw), STOP);
    assert_eq!(
        fw.hardware().gripper_pulse_us,
        RobotParams::BUILT_IN.gripper_open_us
    );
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
fn outputs_stay_at_stop_until_calibrated_and_enabled() {
    let mut fw = firmware();
    let far = enabled_setpoint([300.0, 300.0, 300.0], [0.0; 3]);
    // Enabling before calibration is refused, and nothing moves.
    let enable = setpoint::request::ENABLE as f32;
    expect_error(
        &fw.handle(&far),
        setpoint::ID,
        reasons::NOT_CALIBRATED,
        enable,
    );
    let disabled = report(setpoint::ID, &[(setpoint::request::POSITION[0], 300.0)]);
    assert_eq!(decode(&fw.handle(&disabled)).id, setpoint::ID);
    run(&mut fw, 50);
    assert_eq!(pulses(&fw), STOP);
    calibrate_here(&mut fw);
    run(&mut fw, 50);
    assert_eq!(pulses(&fw), STOP, "calibrated but not enabled");
    assert_eq!(
        flags_of(&mut fw) & (flags::CALIBRATED | flags::ENABLED),
        flags::CALIBRATED
    );
    assert_eq!(decode(&fw.handle(&far)).id, setpoint::ID);
    run(&mut fw, 1);
    assert!(pulses(&fw).iter().all(|&p| p > 1500.0), "{:?}", pulses(&fw));
    assert!(flags_of(&mut fw) & flags::ENABLED != 0);
    // enable = 0: back to stop at once.
    fw.handle(&report(
        setpoint::ID,
        &[(setpoint::request::POSITION[0], 300.0)],
    ));
    assert_eq!(pulses(&fw), STOP);
    run(&mut fw, 10);
    assert_eq!(pulses(&fw), STOP);
}

#[test]
fn a_setpoint_drives_each_servo_towards_it() {
    let mut fw = enabled_here();
    fw.handle(&config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0)]));
    fw.handle(&enabled_setpoint([100.0, 0.0, -50.0], [0.0; 3]));
    run(&mut fw, 1);
    let p = pulses(&fw);
    assert!(p[0] > 1500.0 && p[2] < 1500.0, "{p:?}");
    assert_eq!(p[1], 1500.0, "no error, no gravity term: exact stop");
    assert!(p.iter().all(|x| (1300.0..=1700.0).contains(x)));
    let drive = status_of(&mut fw).slots[status::reply::DRIVE[0]];
    assert!(drive > 0.0 && drive <= 1.0);
}

#[test]
fn gravity_feed_forward_is_the_holding_torque_over_the_stall_torque() {
    let mut fw = enabled_here();
    // Tilt the shoulder to 45 deg so gravity pulls on it, and hold there.
    fw.hardware_mut()
        .set_raw(1, i32::from(POWER_UP_RAW[1]) + 512);
    run(&mut fw, 1);
    fw.handle(&enabled_setpoint([0.0, 512.0, 0.0], [0.0; 3]));
    for payload in [0.0, 0.5] {
        fw.handle(&no_gains(&[(pid_config::request::PAYLOAD_KG, payload)]));
        run(&mut fw, 1);
        let p = RobotParams::BUILT_IN;
        let q = fw.state().position_ticks.map(|t| t * p.rad_per_tick());
        let expected = gravity_commands(&p, &q, payload);
        assert!(expected[1].abs() > 0.02, "the shoulder carries the links");
        let got = fw.state().command;
        for j in 0..3 {
            assert!(
                (got[j] - expected[j]).abs() < 1e-6,
                "{got:?} vs {expected:?}"
            );
        }
        let pulse = p.servo.pulse(expected[1]).us;
        assert_eq!(pulses(&fw)[1], pulse);
    }
    fw.handle(&no_gains(&[(
        pid_config::request::GRAVITY_COMPENSATION,
        0.0,
    )]));
    run(&mut fw, 1);
    assert_eq!(pulses(&fw), STOP);
}

#[test]
fn pid_config_round_trips_and_checks_ranges() {
    let mut fw = firmware();
    use pid_config::request as r;
    let request = config(&[
        (r::KP[0], 10.0),
        (r::KI[1], 2.5),
        (r::KD[2], 0.25),
        (r::WATCHDOG_MS, 500.0),
        (r::FEEDFORWARD_TTL_MS, 250.0),
        (r::PAYLOAD_KG, 0.25),
    ]);
    assert_eq!(
        fw.handle(&request),
        request.as_slice(),
        "the reply is the configuration in force"
    );
    assert_eq!(fw.state().config.watchdog_ms, 500);
    assert_eq!(fw.state().config.feedforward_ttl_ms, 250);
    for (slot, value) in [
        (r::KD[0], r::KD_MAX * 2.0),
        (r::LOAD_CELL_SAMPLES, 2.5),
        (r::FEEDFORWARD_TTL_MS, 5.0),
        (r::FEEDFORWARD_TTL_MS, 2000.0),
        (r::PAYLOAD_KG, 2.0),
        (r::POLARITY_MASK, 64.0),
    ] {
        let reply = fw.handle(&config(&[(slot, value)]));
        expect_error(&reply, pid_config::ID, reasons::OUT_OF_RANGE, slot as f32);
    }
}

#[test]
fn relative_calibration_makes_the_pose_read_zero_and_is_idempotent() {
    let mut fw = firmware();
    fw.hardware_mut().set_raw(0, 3000);
    run(&mut fw, 5);
    calibrate_here(&mut fw);
    let p = status::reply::POSITION;
    let after = status_of(&mut fw);
    assert_eq!(
        [after.slots[p[0]], after.slots[p[1]], after.slots[p[2]]],
        [0.0; 3]
    );
    let home = fw.state().home_offset_ticks;
    assert_eq!(home[0], 3000.0);
    calibrate_here(&mut fw);
    assert_eq!(
        fw.state().home_offset_ticks,
        home,
        "twice in one pose changes nothing"
    );
    let c = calibration::request::POSITION;
    // Negative shifts wrap into 0..4096.
    let reply = decode(&fw.handle(&report(calibration::ID, &[(c[0], -3010.0)])));
    assert_eq!(reply.slots[calibration::reply::HOME_OFFSET[0]], 4086.0);
    assert_eq!(reply.slots[calibration::reply::CALIBRATED], 1.0);
    assert_eq!(reply.slots[calibration::reply::STORED], 0.0);
}

#[test]
fn calibration_disables_and_clear_forgets() {
    let mut fw = enabled_here();
    let cal = calibration::request::MODE;
    let reply = decode(&fw.handle(&report(
        calibration::ID,
        &[(cal, calibration::request::MODE_CLEAR)],
    )));
    assert_eq!(reply.slots[calibration::reply::CALIBRATED], 0.0);
    assert_eq!(flags_of(&mut fw) & (flags::CALIBRATED | flags::ENABLED), 0);
    run(&mut fw, 5);
    assert_eq!(pulses(&fw), STOP);
    let bad = report(
        calibration::ID,
        &[
            (cal, calibration::request::MODE_ABSOLUTE),
            (calibration::request::POSITION[1], 4096.0),
        ],
    );
    let slot = calibration::request::POSITION[1] as f32;
    expect_error(
        &fw.handle(&bad),
        calibration::ID,
        reasons::OUT_OF_RANGE,
        slot,
    );
    expect_error(
        &fw.handle(&report(calibration::ID, &[(cal, 3.0)])),
        calibration::ID,
        reasons::BAD_COMMAND,
        cal as f32,
    );
}

#[test]
fn a_stored_calibration_is_loaded_at_power_up() {
    let mut fw = firmware();
    let c = calibration::request::POSITION;
    let absolute = report(
        calibration::ID,
        &[
            (
                calibration::request::MODE,
                calibration::request::MODE_ABSOLUTE,
            ),
            (calibration::request::STORE, 1.0),
            (c[0], 100.0),
            (c[1], 2000.0),
            (c[2], 4095.0),
        ],
    );
    let reply = decode(&fw.handle(&absolute));
    assert_eq!(reply.slots[calibration::reply::STORED], 1.0);
    assert_eq!(fw.hardware().flash_writes, 1);
    let page = fw.hardware().page;
    assert_eq!(
        CalibrationRecord::decode(&page).unwrap().home_offset_ticks,
        [100.0, 2000.0, 4095.0]
    );

    // Reset: a new firmware on the same board (same flash).
    let mut board = power_up();
    board.page = page;
    let mut fw = Firmware::new(RobotParams::BUILT_IN, board.clone());
    assert_eq!(fw.state().home_offset_ticks, [100.0, 2000.0, 4095.0]);
    assert!(flags_of(&mut fw) & flags::CALIBRATED != 0);
    assert!(
        !fw.state().enabled,
        "loaded, but the drives wait for an enabled setpoint"
    );
    let stored = decode(&fw.handle(&report(calibration::ID, &[])));
    assert_eq!(
        stored.slots[calibration::reply::STORED],
        0.0,
        "changed since: not stored"
    );

    // A corrupted page is not used.
    board.page[13] ^= 0x40;
    let mut fw = Firmware::new(RobotParams::BUILT_IN, board.clone());
    assert_eq!(flags_of(&mut fw) & flags::CALIBRATED, 0);

    // A failed write says so.
    let mut fw = firmware();
    fw.hardware_mut().flash_fails = true;
    let reply = decode(&fw.handle(&absolute));
    assert_eq!(reply.slots[calibration::reply::STORED], 0.0);
    assert_eq!(reply.slots[calibration::reply::CALIBRATED], 1.0);
}

#[test]
fn an_encoder_fault_stops_that_joint_and_sets_its_flag() {
    for kind in [
        EncoderFault::Parity,
        EncoderFault::AlarmHigh,
        EncoderFault::AlarmLow,
        EncoderFault::ErrorFlag,
        EncoderFault::Bus,
    ] {
        let mut fw = enabled_here();
        fw.handle(&enabled_setpoint([200.0, 200.0, 200.0], [0.0; 3]));
        run(&mut fw, 1);
        assert!(pulses(&fw).iter().all(|&p| p > 1500.0));
        let before = fw.state().position_ticks[1];
        if kind == EncoderFault::Bus {
            fw.hardware_mut().chips[1].dead = true;
        } else {
            fw.hardware_mut().chips[1].fault = Some((kind, 3));
        }
        // The chip would now report another angle: a faulted reading must not move anything.
        fw.hardware_mut().set_raw(1, 1000);
        run(&mut fw, 1);
        let p = pulses(&fw);
        assert_eq!(p[1], 1500.0, "{kind:?}: the faulted joint stops");
        assert!(
            p[0] > 1500.0 && p[2] > 1500.0,
            "{kind:?}: the others keep going"
        );
        assert_eq!(
            fw.state().position_ticks[1],
            before,
            "{kind:?}: last good reading kept"
        );
        let f = flags_of(&mut fw);
        assert_eq!(
            f & flags::ENCODER_FAULT[1],
            flags::ENCODER_FAULT[1],
            "{kind:?}"
        );
        assert_eq!(f & (flags::ENCODER_FAULT[0] | flags::ENCODER_FAULT[2]), 0);
        // A relative calibration on a faulting encoder is refused.
        let cal = calibration::request::POSITION[1] as f32;
        expect_error(
            &fw.handle(&report(calibration::ID, &[])),
            calibration::ID,
            reasons::ENCODER_FAULT,
            cal,
        );
        // The chip recovers: the joint stays stopped, flag set, until a new setpoint.
        fw.hardware_mut().chips[1].dead = false;
        fw.hardware_mut().set_raw(1, i32::from(POWER_UP_RAW[1]) + 5);
        run(&mut fw, 5);
        assert_eq!(pulses(&fw)[1], 1500.0, "{kind:?}");
        assert!(flags_of(&mut fw) & flags::ENCODER_FAULT[1] != 0);
        fw.handle(&enabled_setpoint([200.0, 200.0, 200.0], [0.0; 3]));
        run(&mut fw, 1);
        assert!(
            pulses(&fw)[1] > 1500.0,
            "{kind:?}: driven again after a new setpoint"
        );
        assert_eq!(flags_of(&mut fw) & flags::ENCODER_FAULT[1], 0);
    }
}

#[test]
fn a_large_feed_forward_is_refused_and_an_expired_one_stops_adding() {
    let mut fw = enabled_here();
    let max_ticks_s =
        RobotParams::BUILT_IN.joints[0].max_velocity_rad_s / RobotParams::BUILT_IN.rad_per_tick();
    let v0 = setpoint::request::VELOCITY[0] as f32;
    expect_error(
        &fw.handle(&enabled_setpoint([0.0; 3], [max_ticks_s + 1.0, 0.0, 0.0])),
        setpoint::ID,
        reasons::OUT_OF_RANGE,
        v0,
    );
    expect_error(
        &fw.handle(&enabled_setpoint([0.0; 3], [0.0, -5000.0, 0.0])),
        setpoint::ID,
        reasons::OUT_OF_RANGE,
        setpoint::request::VELOCITY[1] as f32,
    );
    // Only the feed-forward acts: no gains, no gravity.
    fw.handle(&no_gains(&[
        (pid_config::request::GRAVITY_COMPENSATION, 0.0),
        (pid_config::request::FEEDFORWARD_TTL_MS, 100.0),
    ]));
    fw.handle(&enabled_setpoint([0.0; 3], [300.0, 0.0, 0.0]));
    run(&mut fw, 100);
    let expected = 300.0 * RobotParams::BUILT_IN.rad_per_tick()
        / RobotParams::BUILT_IN.joints[0].no_load_speed_rad_s;
    assert!((fw.state().command[0] - expected).abs() < 1e-6);
    assert_eq!(flags_of(&mut fw) & flags::FEEDFORWARD_EXPIRED, 0);
    run(&mut fw, 1);
    assert_eq!(pulses(&fw), STOP, "expired after 100 ms");
    assert!(flags_of(&mut fw) & flags::FEEDFORWARD_EXPIRED != 0);
    fw.handle(&enabled_setpoint([0.0; 3], [300.0, 0.0, 0.0]));
    assert_eq!(
        flags_of(&mut fw) & flags::FEEDFORWARD_EXPIRED,
        0,
        "a new setpoint renews it"
    );
}

#[test]
fn drive_toward_a_passed_limit_is_cut() {
    let mut fw = enabled_here();
    let p = RobotParams::BUILT_IN;
    let upper = (p.joints[0].upper_rad / p.rad_per_tick()).floor();
    fw.handle(&no_gains(&[(
        pid_config::request::GRAVITY_COMPENSATION,
        0.0,
    )]));
    // Pushed up by the feed-forward: drives while inside, cut once measured beyond.
    fw.handle(&enabled_setpoint([upper, 0.0, 0.0], [200.0, 0.0, 0.0]));
    fw.hardware_mut()
        .set_raw(0, i32::from(POWER_UP_RAW[0]) + upper as i32 - 5);
    run(&mut fw, 1);
    assert!(pulses(&fw)[0] > 1500.0);
    assert_eq!(flags_of(&mut fw) & flags::LIMIT_STOP[0], 0);
    fw.handle(&enabled_setpoint([upper, 0.0, 0.0], [200.0, 0.0, 0.0]));
    fw.hardware_mut()
        .set_raw(0, i32::from(POWER_UP_RAW[0]) + upper as i32 + 5);
    run(&mut fw, 1);
    assert_eq!(pulses(&fw)[0], 1500.0);
    assert!(flags_of(&mut fw) & flags::LIMIT_STOP[0] != 0);
    // Drive back inside is kept: a setpoint inside pulls it back.
    fw.handle(&config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0)]));
    fw.handle(&enabled_setpoint([upper - 100.0, 0.0, 0.0], [0.0; 3]));
    run(&mut fw, 1);
    assert!(pulses(&fw)[0] < 1500.0);
}

/// A joint whose motor is wired reversed: the joint turns opposite to the command.
#[test]
fn a_joint_running_away_from_its_setpoint_is_stopped() {
    let mut fw = enabled_here();
    fw.handle(&config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0)]));
    fw.handle(&enabled_setpoint([0.0, 40.0, 0.0], [0.0; 3]));
    let mut q = f64::from(POWER_UP_RAW[1]);
    let no_load_ticks_s = f64::from(RobotParams::BUILT_IN.joints[1].no_load_speed_rad_s)
        / f64::from(RobotParams::BUILT_IN.rad_per_tick());
    let mut stopped_at = None;
    for t in 0..1000 {
        run(&mut fw, 1);
        let u = (f64::from(pulses(&fw)[1]) - 1500.0) / 200.0;
        q -= u * no_load_ticks_s * 1e-3; // reversed
        fw.hardware_mut().set_raw(1, q.floor() as i32);
        if fw.state().runaway_stop[1] {
            stopped_at = Some(t);
            break;
        }
    }
    let t = stopped_at.expect("the runaway guard tripped");
    assert!(t < 400, "tripped after {t} ms");
    assert_eq!(pulses(&fw)[1], 1500.0);
    assert!(flags_of(&mut fw) & flags::RUNAWAY_STOP[1] != 0);
    run(&mut fw, 50);
    assert_eq!(pulses(&fw)[1], 1500.0, "stays stopped");
    // A host streaming setpoints does not release it: re-sent setpoints keep the joint stopped.
    for _ in 0..20 {
        fw.handle(&enabled_setpoint([0.0, 40.0, 0.0], [0.0; 3]));
        run(&mut fw, 10);
        assert_eq!(
            pulses(&fw)[1],
            1500.0,
            "a re-sent setpoint released the runaway latch"
        );
    }
    assert!(flags_of(&mut fw) & flags::RUNAWAY_STOP[1] != 0);
    // Only disabling and enabling again clears it.
    fw.handle(&report(setpoint::ID, &[(setpoint::request::ENABLE, 0.0)]));
    fw.handle(&enabled_setpoint([0.0; 3], [0.0; 3]));
    assert_eq!(flags_of(&mut fw) & flags::RUNAWAY_STOP[1], 0);
}

#[test]
fn polarity_mask_flips_the_drive_and_the_encoder() {
    let mut fw = enabled_here();
    fw.handle(&config(&[(pid_config::request::GRAVITY_COMPENSATION, 0.0)]));
    fw.handle(&enabled_setpoint([100.0, 0.0, 0.0], [0.0; 3]));
    run(&mut fw, 1);
    let forward = pulses(&fw)[0];
    assert!(forward > 1500.0);
    // Motor 0 reversed: the same command goes out as the mirrored pulse; the drives are
    // disabled by the change until the next enabled setpoint.
    fw.handle(&config(&[
        (pid_config::request::GRAVITY_COMPENSATION, 0.0),
        (pid_config::request::POLARITY_MASK, 1.0),
    ]));
    assert_eq!(pulses(&fw), STOP);
    assert!(
        fw.state().calibrated,
        "motor polarity keeps the calibration"
    );
    fw.handle(&enabled_setpoint([100.0, 0.0, 0.0], [0.0; 3]));
    run(&mut fw, 1);
    assert_eq!(pulses(&fw)[0], 3000.0 - forward);
    assert!(
        fw.state().command[0] > 0.0,
        "drive[0] still reports toward +q"
    );
    // Encoder 1 reversed: positions count the other way and the calibration is gone.
    fw.hardware_mut()
        .set_raw(1, i32::from(POWER_UP_RAW[1]) + 10);
    run(&mut fw, 1);
    let reply = fw.handle(&config(&[(pid_config::request::POLARITY_MASK, 8.0 * 2.0)]));
    assert_eq!(decode(&reply).slots[pid_config::reply::POLARITY_MASK], 16.0);
    assert_eq!(flags_of(&mut fw) & (flags::CALIBRATED | flags::ENABLED), 0);
    calibrate_here(&mut fw);
    fw.hardware_mut()
        .set_raw(1, i32::from(POWER_UP_RAW[1]) + 20);
    run(&mut fw, 1);
    assert_eq!(status_of(&mut fw).slots[status::reply::POSITION[1]], -10.0);
}

#[test]
fn watchdog_holds_after_silence_and_a_setpoint_releases_it() {
    let mut fw = enabled_here();
    fw.handle(&enabled_setpoint([300.0, 0.0, 0.0], [0.0; 3]));
    run(&mut fw, 150);
    status_of(&mut fw); // the host is alive: the timer restarts
    run(&mut fw, 150);
    assert!(!fw.state().watchdog_hold);
    fw.hardware_mut()
        .set_raw(0, i32::from(POWER_UP_RAW[0]) + 40); // got as far as 40 ticks
    run(&mut fw, 60);
    assert!(fw.state().watchdog_hold);
    assert!(flags_of(&mut fw) & flags::WATCHDOG_HOLD != 0);
    let hold = fw.state().setpoint_rad[0] / RobotParams::BUILT_IN.rad_per_tick();
    assert!(
        (hold - 40.0).abs() < 1e-3,
        "held at the pose, not the old target: {hold}"
    );
    run(&mut fw, 1);
    assert!(
        (pulses(&fw)[0] - 1500.0).abs() <= 10.0,
        "holding, not driving to 300"
    );
    fw.handle(&enabled_setpoint([300.0, 0.0, 0.0], [0.0; 3]));
    assert!(!fw.state().watchdog_hold);
}

#[test]
fn status_averages_the_last_n_load_cell_samples() {
    let mut fw = firmware();
    fw.handle(&config(&[(pid_config::request::LOAD_CELL_SAMPLES, 4.0)]));
    for k in 0..10u16 {
        fw.hardware_mut().counts = [k, 0, 100 * k];
        run(&mut fw, 1);
    }
    let r = status_of(&mut fw);
    assert_eq!(
        r.slots[status::reply::TORQUE[0]],
        (6.0 + 7.0 + 8.0 + 9.0) / 4.0
    );
    assert_eq!(r.slots[status::reply::TORQUE[2]], 750.0);
    // An impossible 12-bit count is a bad conversion: the last good one stands.
    fw.hardware_mut().counts = [5000, 0, 0];
    fw.handle(&config(&[(pid_config::request::LOAD_CELL_SAMPLES, 1.0)]));
    run(&mut fw, 1);
    assert_eq!(status_of(&mut fw).slots[status::reply::TORQUE[0]], 9.0);
}

#[test]
fn gripper_sends_its_pulses_and_replies_with_the_command_only() {
    let mut fw = firmware();
    let c = gripper::request::COMMAND;
    let reply = decode(&fw.handle(&report(
        gripper::ID,
        &[(c, gripper::request::COMMAND_CLOSE)],
    )));
    assert_eq!(reply.slots[gripper::reply::COMMAND], 1.0);
    assert_eq!(reply.slots[1..], [0.0; 14]);
    assert_eq!(
        fw.hardware().gripper_pulse_us,
        RobotParams::BUILT_IN.gripper_closed_us
    );
    assert_eq!(
        status_of(&mut fw).slots[status::reply::GRIPPER_COMMAND],
        0.0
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

#[test]
fn the_panic_routine_stops_every_joint_and_the_iwdg_reset_is_reported() {
    let mut fw = enabled_here();
    fw.handle(&enabled_setpoint([300.0, 300.0, 300.0], [0.0; 3]));
    run(&mut fw, 1);
    assert!(pulses(&fw).iter().all(|&p| p != 1500.0));
    assert_eq!(fw.panic_pulses_us(), STOP);
    assert_eq!(flags_of(&mut fw) & flags::IWDG_RESET, 0);
    let mut board = power_up();
    board.iwdg_reset = true;
    let mut fw = Firmware::new(RobotParams::BUILT_IN, board);
    assert!(flags_of(&mut fw) & flags::IWDG_RESET != 0);
    let _ = spec::VERSION;
}

#[test]
fn a_slow_move_reads_a_steady_speed_in_the_status() {
    // 0.05 rad/s is 32.6 ticks/s: the count changes every ~31 ms. A 1 ms difference through a
    // short filter would swing between 0 and 0.31 rad/s; the status must read about 0.05.
    let mut fw = firmware();
    let rad_per_tick = f64::from(RobotParams::BUILT_IN.rad_per_tick());
    let start = f64::from(POWER_UP_RAW[0]) + 0.5;
    let mut speeds = Vec::new();
    for t in 1..=3000u64 {
        let ticks = start + 0.05 * t as f64 * 1e-3 / rad_per_tick;
        fw.hardware_mut().set_raw(0, ticks.floor() as i32);
        run(&mut fw, 1);
        if t > 200 {
            let v = status_of(&mut fw).slots[status::reply::VELOCITY[0]];
            speeds.push(f64::from(v) * rad_per_tick);
        }
    }
    let lo = speeds.iter().cloned().fold(f64::MAX, f64::min);
    let hi = speeds.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        lo > 0.045 && hi < 0.055,
        "status speed spans {lo}..{hi} rad/s"
    );
}
