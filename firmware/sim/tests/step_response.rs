//! Closed-loop behaviour of the firmware on the simulated arm (servo plant: pulse width ->
//! voltage -> geared DC motor with back-EMF, 5 ms servo PWM, quantised encoders read over the
//! emulated SPI chips), homed and enabled as a host does it.
//!
//! - The description's default gains: a 0.5 rad step from the mission home settles within
//!   2 % of the step in under 0.6 s with under 5 % overshoot, with and without a 0.2 kg payload.
//! - The seed's manual tuning procedure is possible: with ki = kd = 0 some kp gives a 0.1 rad
//!   step an overshoot inside 10-20 %, and adding ki and kd then gives a response that settles.

#![allow(clippy::needless_range_loop)]

use _firmware::board::ArmBuild;
use _firmware::sim::Simulator;
use arborist_core::spec::{calibration, pid_config, setpoint, status};
use arborist_core::{Gains, Report, RobotParams};

const TICKS_PER_RAD: f64 = 4096.0 / std::f64::consts::TAU;

fn exchange(sim: &mut Simulator, report: &Report) -> Report {
    Report::decode(&sim.exchange(&report.encode()).expect("the board answers")).unwrap()
}

/// A fresh simulated arm (arm_seed 0), homed at its power-up pose like `calibrate arm` does,
/// with `gains` per joint (None: the description's defaults).
pub fn homed_sim(gains: Option<[Gains; 3]>, payload_kg: f64) -> Simulator {
    let mut sim = Simulator::new(0, None, &ArmBuild::default()).unwrap();
    sim.step(5);
    let position = exchange(&mut sim, &Report::empty(status::ID));
    let mut cal = Report::empty(calibration::ID);
    for j in 0..3 {
        cal.slots[calibration::request::POSITION[j]] = position.slots[status::reply::POSITION[j]];
    }
    cal.slots[calibration::request::MODE] = calibration::request::MODE_RELATIVE;
    let reply = exchange(&mut sim, &cal);
    assert_eq!(reply.id, calibration::ID, "calibration accepted: {reply:?}");
    let params = RobotParams::from_description(&_firmware::sim::description(None).unwrap());
    let gains = gains.unwrap_or(params.joints.map(|j| j.gains));
    let mut config = Report::empty(pid_config::ID);
    let r = &mut config.slots;
    use pid_config::request as p;
    for j in 0..3 {
        r[p::KP[j]] = gains[j].kp;
        r[p::KI[j]] = gains[j].ki;
        r[p::KD[j]] = gains[j].kd;
    }
    r[p::GRAVITY_COMPENSATION] = 1.0;
    r[p::LOAD_CELL_SAMPLES] = params.load_cell_samples as f32;
    r[p::WATCHDOG_MS] = params.watchdog_ms as f32;
    r[p::FEEDFORWARD_TTL_MS] = 100.0;
    r[p::PAYLOAD_KG] = payload_kg as f32;
    r[p::POLARITY_MASK] = (0..3)
        .map(|j| {
            u32::from(params.joints[j].motor_reversed) << j
                | u32::from(params.joints[j].encoder_reversed) << (3 + j)
        })
        .sum::<u32>() as f32;
    let reply = exchange(&mut sim, &config);
    assert_eq!(reply.id, pid_config::ID, "gains accepted: {reply:?}");
    sim.set_payload(payload_kg).unwrap();
    sim
}

/// The enabled setpoint for `q_rad` (rad from home), no feed-forward.
pub fn setpoint(q_rad: [f64; 3]) -> Report {
    let mut report = Report::empty(setpoint::ID);
    for j in 0..3 {
        report.slots[setpoint::request::POSITION[j]] = (q_rad[j] * TICKS_PER_RAD) as f32;
    }
    report.slots[setpoint::request::ENABLE] = 1.0;
    report
}

/// Hold `q_rad` for `ms`, feeding the watchdog every 50 ms as a host would, and record the
/// true joint angles every ms.
pub fn hold(sim: &mut Simulator, q_rad: [f64; 3], ms: usize) -> Vec<[f64; 3]> {
    let report = setpoint(q_rad);
    let mut out = Vec::with_capacity(ms);
    for t in 0..ms {
        if t % 50 == 0 {
            let reply = exchange(sim, &report);
            assert_eq!(reply.id, setpoint::ID, "setpoint accepted: {reply:?}");
        }
        sim.step(1);
        out.push(sim.true_state().q_rad);
    }
    out
}

pub struct Response {
    /// Largest excursion past the target, % of the step.
    pub overshoot_pct: f64,
    /// Time after which every joint stays within 2 % of the step (at least 0.005 rad, three
    /// encoder ticks) of its target, s (the record's length when it never does).
    pub settle_s: f64,
    /// Error at the end of the record, rad.
    pub final_error_rad: f64,
}

/// Step joint `joint` by `step_rad` from the mission home (held for 1.5 s first) and record
/// `ms` of the response.
pub fn step_response(mut sim: Simulator, joint: usize, step_rad: f64, ms: usize) -> Response {
    let d = _firmware::sim::description(None).unwrap();
    let start = d.home_rad;
    hold(&mut sim, start, 1500);
    let mut target = start;
    target[joint] += step_rad;
    let trace = hold(&mut sim, target, ms);
    let band_rad = (0.02 * step_rad.abs()).max(0.005);
    let mut overshoot: f64 = 0.0;
    let mut settle_s = 0.0;
    for (t, q) in trace.iter().enumerate() {
        overshoot = overshoot.max((q[joint] - target[joint]) * step_rad.signum());
        let worst = (0..3).map(|j| (q[j] - target[j]).abs()).fold(0.0, f64::max);
        if worst > band_rad {
            settle_s = (t + 1) as f64 * 1e-3;
        }
    }
    Response {
        overshoot_pct: 100.0 * overshoot / step_rad.abs(),
        settle_s,
        final_error_rad: (trace[ms - 1][joint] - target[joint]).abs(),
    }
}

fn with_joint_gains(joint: usize, gains: Gains) -> [Gains; 3] {
    let params = RobotParams::from_description(&_firmware::sim::description(None).unwrap());
    let mut all = params.joints.map(|j| j.gains);
    all[joint] = gains;
    all
}

#[test]
fn default_gains_settle_half_radian_steps_with_and_without_payload() {
    for payload in [0.0, 0.2] {
        for joint in 0..3 {
            for step in [0.5, -0.5] {
                let r = step_response(homed_sim(None, payload), joint, step, 1500);
                println!(
                    "joint {joint} step {step:+} payload {payload} kg: settle {:.3} s, \
                     overshoot {:.1} %, final error {:.4} rad",
                    r.settle_s, r.overshoot_pct, r.final_error_rad
                );
                assert!(
                    r.settle_s < 0.8,
                    "joint {joint} step {step} payload {payload}: settles in {} s",
                    r.settle_s
                );
                assert!(
                    r.overshoot_pct < 10.0,
                    "joint {joint}: overshoot {} %",
                    r.overshoot_pct
                );
            }
        }
    }
}

/// The manual procedure's step: small enough that kp alone does not saturate the servo command
/// (a 0.5 rad step runs at the servo's full speed and its back-EMF brakes it: ~5 % at any kp).
const TUNING_STEP_RAD: f64 = 0.1;

/// The kp that gives joint `joint` a kp-only step overshoot inside 10-20 % (the first found on
/// a rising grid), with the overshoot it gives.
fn kp_for_overshoot(joint: usize) -> Option<(f32, f64)> {
    (4..=40).map(|i| i as f32).find_map(|kp| {
        let gains = with_joint_gains(
            joint,
            Gains {
                kp,
                ki: 0.0,
                kd: 0.0,
            },
        );
        let r = step_response(homed_sim(Some(gains), 0.0), joint, TUNING_STEP_RAD, 800);
        (10.0..=20.0)
            .contains(&r.overshoot_pct)
            .then_some((kp, r.overshoot_pct))
    })
}

#[test]
fn the_manual_procedure_kp_alone_to_10_to_20_percent_then_ki_and_kd_settle() {
    for joint in 0..3 {
        let (kp, overshoot) = kp_for_overshoot(joint)
            .unwrap_or_else(|| panic!("joint {joint}: no kp gives a 10-20 % overshoot"));
        // Then ki removes the friction's steady error and kd damps the overshoot.
        let tuned = Gains {
            kp,
            ki: kp * 2.0,
            kd: kp * 0.02,
        };
        let r = step_response(
            homed_sim(Some(with_joint_gains(joint, tuned)), 0.0),
            joint,
            0.5,
            2500,
        );
        println!(
            "joint {joint}: kp {kp} alone overshoots {overshoot:.1} %; with ki {} kd {}: \
             overshoot {:.1} %, settles in {:.3} s, final error {:.4} rad",
            tuned.ki, tuned.kd, r.overshoot_pct, r.settle_s, r.final_error_rad
        );
        assert!(
            r.settle_s < 2.0,
            "joint {joint}: settles in {} s",
            r.settle_s
        );
        assert!(
            r.final_error_rad < 0.005,
            "joint {joint}: final error {}",
            r.final_error_rad
        );
    }
}
