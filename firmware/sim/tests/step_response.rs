//! Closed-loop behaviour of the firmware on the simulated arm with the description's default
//! gains: a 0.5 rad step settles within 0.01 rad well under 1 s, with modest overshoot, with and
//! without a 0.2 kg payload.

#![allow(clippy::needless_range_loop)]

use _firmware::sim::Simulator;
use arborist_core::spec::setpoint;
use arborist_core::Report;

pub struct Response {
    pub settle_s: f64,
    pub overshoot_rad: f64,
}

/// Step joint `joint` by `step_rad` from the home pose and record the response for 1.5 s.
pub fn step_response(joint: usize, step_rad: f64, payload_kg: f64) -> Response {
    step_response_with(
        Simulator::new(0, None).unwrap(),
        joint,
        step_rad,
        payload_kg,
    )
}

/// The same, on a prepared simulator (e.g. with other gains).
pub fn step_response_with(
    mut sim: Simulator,
    joint: usize,
    step_rad: f64,
    payload_kg: f64,
) -> Response {
    let home = sim.true_state().q_rad;
    sim.set_payload(payload_kg).unwrap();
    let mut target = home;
    target[joint] += step_rad;
    let rad_per_tick = std::f64::consts::TAU / 4096.0;
    let mut report = Report::empty(setpoint::ID);
    for j in 0..3 {
        report.slots[setpoint::request::POSITION[j]] = (target[j] / rad_per_tick) as f32;
    }
    let mut settle_s = 0.0;
    let mut overshoot_rad: f64 = 0.0;
    for ms in 0..1500 {
        if ms % 50 == 0 {
            sim.exchange(&report.encode()); // keep the watchdog fed, as a host would
        }
        sim.step(1);
        let q = sim.true_state().q_rad;
        let error = q[joint] - target[joint];
        overshoot_rad = overshoot_rad.max(error * step_rad.signum());
        let worst = (0..3).map(|j| (q[j] - target[j]).abs()).fold(0.0, f64::max);
        if worst > 0.01 {
            settle_s = (ms + 1) as f64 * 1e-3;
        }
    }
    Response {
        settle_s,
        overshoot_rad,
    }
}

#[test]
fn half_radian_steps_settle_quickly_with_and_without_payload() {
    for payload in [0.0, 0.2] {
        for joint in 0..3 {
            for step in [0.5, -0.5] {
                let r = step_response(joint, step, payload);
                println!(
                    "joint {joint} step {step:+} payload {payload} kg: settle {:.3} s, overshoot {:.4} rad",
                    r.settle_s, r.overshoot_rad
                );
                assert!(
                    r.settle_s < 0.4,
                    "joint {joint} step {step} payload {payload}: settles in {} s",
                    r.settle_s
                );
                assert!(
                    r.overshoot_rad < 0.02,
                    "joint {joint}: overshoot {} rad",
                    r.overshoot_rad
                );
            }
        }
    }
}
