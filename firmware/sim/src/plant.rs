//! A physical model of the 3-DoF arm: rigid-body dynamics of point masses on the DH chain
//! (`dynamics`), each joint driven by its continuous-rotation servo (`servo_motor`: pulse width
//! -> motor voltage -> geared DC motor with back-EMF), gear friction, hard end stops a little
//! beyond the joint limits, gravity from the links and the payload. The servos act on the pulse
//! they last received: a new pulse arrives once per PWM period (5 ms on the course firmware).
//! The torque each joint's load cell feels (the gear block's output) is kept for the ADC.
//! Deterministic; time advances in 1 ms steps.

use crate::dynamics::{dynamics, solve_spd, V3};
use crate::gripper::Jaw;
use crate::servo_motor::ServoMotor;
use arborist_description::Description;

/// The plant integrates with this many sub-steps per 1 ms firmware tick (semi-implicit Euler
/// with the damping implicit: one step per tick gives the same step responses as two).
const SUBSTEPS: u64 = 1;
/// Sub-step length, µs.
const SUBSTEP_US: u64 = 1000 / SUBSTEPS;
/// Heaviest payload the world may hang on the tool, kg.
pub const MAX_PAYLOAD_KG: f64 = 5.0;

/// The arm's mechanics and actuators (its sensors are emulated by the board, `board.rs`).
#[derive(Debug, Clone)]
pub struct Plant {
    d: Description,
    motors: [ServoMotor; 3],
    q_rad: V3,
    qd_rad_s: V3,
    /// The pulse each servo acts on now (latched at the start of a PWM period), µs.
    acting_us: [Option<f64>; 3],
    /// The pulse the board outputs now, µs (the servo takes it at the next period).
    output_us: [Option<f64>; 3],
    next_period_us: u64,
    period_us: u64,
    link_torque_nm: V3,
    payload_kg: f64,
    time_us: u64,
    jaw: Jaw,
}

impl Plant {
    /// The arm at rest at `q_rad`, servos not driven yet, gripper open, time 0. `motor_sign[j]`
    /// is +1 when a pulse above stop turns joint j toward +q (as wired), else -1.
    pub fn new(d: Description, q_rad: V3, motor_sign: [f64; 3]) -> Self {
        let motors = [0, 1, 2].map(|k| ServoMotor::new(&d.drive, &d.joints[k], motor_sign[k]));
        let period_us = (d.drive.pwm_period_ms * 1000.0).round().max(1.0) as u64;
        Plant {
            motors,
            q_rad,
            qd_rad_s: [0.0; 3],
            acting_us: [None; 3],
            output_us: [None; 3],
            next_period_us: 0,
            period_us,
            link_torque_nm: [0.0; 3],
            payload_kg: 0.0,
            time_us: 0,
            jaw: Jaw::new(&d.gripper, 1.0),
            d,
        }
    }

    pub fn description(&self) -> &Description {
        &self.d
    }

    pub fn q_rad(&self) -> V3 {
        self.q_rad
    }

    pub fn qd_rad_s(&self) -> V3 {
        self.qd_rad_s
    }

    pub fn time_ms(&self) -> u64 {
        self.time_us / 1000
    }

    pub fn payload_kg(&self) -> f64 {
        self.payload_kg
    }

    /// The torque through each joint's gear block (what its load cell feels), N·m.
    pub fn link_torque_nm(&self) -> V3 {
        self.link_torque_nm
    }

    /// The servos' supply fraction now (after deadband and saturation), toward +q, -1..=1.
    pub fn drive_fraction(&self) -> V3 {
        [0, 1, 2].map(|k| self.motors[k].drive_fraction(self.acting_us[k]))
    }

    /// The board's joint servo outputs, µs; each servo takes its pulse at the next period.
    pub fn set_joint_pulses_us(&mut self, pulse_us: [f32; 3]) {
        self.output_us = pulse_us.map(|p| Some(f64::from(p)));
    }

    /// The board's gripper servo output, µs.
    pub fn set_gripper_pulse_us(&mut self, pulse_us: f32) {
        self.jaw.set_pulse_us(f64::from(pulse_us));
    }

    /// Hang `mass_kg` on the tool (0 to drop it). The caller validates the range.
    pub fn set_payload(&mut self, mass_kg: f64) {
        self.payload_kg = mass_kg;
    }

    /// Put an object between the jaws that stops them at `opening` (0..1; 0 removes it).
    /// The caller validates the range.
    pub fn set_gripper_obstruction(&mut self, opening: f64) {
        self.jaw.set_obstruction(opening);
    }

    /// The opening at which the jaws are blocked, 0 when nothing is between them.
    pub fn gripper_obstruction(&self) -> f64 {
        self.jaw.obstruction()
    }

    /// The jaw's true opening, 0 closed .. 1 open: the world's knowledge, never the board's.
    pub fn gripper_opening(&self) -> f64 {
        self.jaw.opening()
    }

    /// The arm at rest where it is, its friction holding it: the load cells feel gravity.
    pub fn settle_at_rest(&mut self) {
        self.qd_rad_s = [0.0; 3];
        self.link_torque_nm = self.gravity_nm();
    }

    /// Gravity holding torques at the present pose and payload, N·m.
    pub fn gravity_nm(&self) -> V3 {
        dynamics(&self.d, &self.q_rad, &[0.0; 3], self.payload_kg).2
    }

    /// Advance the arm and the gripper by 1 ms.
    pub fn step_1ms(&mut self) {
        for _ in 0..SUBSTEPS {
            if self.time_us >= self.next_period_us {
                self.acting_us = self.output_us;
                self.next_period_us += self.period_us;
            }
            self.substep(SUBSTEP_US as f64 * 1e-6);
            self.time_us += SUBSTEP_US;
        }
        self.jaw.step(1e-3);
    }

    /// One explicit step of the rigid body, with the back-EMF and viscous damping implicit
    /// (stable for any damping) and Coulomb friction as an impulse that can stop a joint but
    /// never reverse it (so a joint at rest stays there while the friction can hold it).
    fn substep(&mut self, dt: f64) {
        let (q, qd) = (self.q_rad, self.qd_rad_s);
        let (rigid, bias, gravity) = dynamics(&self.d, &q, &qd, self.payload_kg);
        let fraction = self.drive_fraction();
        let mut m = rigid;
        let mut rhs = [0.0; 3];
        for k in 0..3 {
            let motor = &self.motors[k];
            let damping = motor.damping_nm_s_rad() + self.d.joints[k].viscous_friction_nm_s_rad;
            rhs[k] = motor.stall_nm() * fraction[k] - damping * qd[k] - bias[k] - gravity[k];
            m[k][k] += dt * damping;
        }
        let accel = solve_spd(&m, &rhs);
        let mut v = [0.0; 3];
        for k in 0..3 {
            let free_v = qd[k] + dt * accel[k];
            let dv = dt * self.d.joints[k].coulomb_friction_nm / m[k][k];
            v[k] = if free_v.abs() <= dv {
                0.0
            } else {
                free_v - dv.copysign(free_v)
            };
        }
        // The gear block's output torque (what the load cell feels) is what moves the links:
        // their inertia (rotor excluded), velocity bias and gravity.
        let a = [0, 1, 2].map(|k| (v[k] - qd[k]) / dt);
        for k in 0..3 {
            let link_inertia: f64 = (0..3).map(|c| rigid[k][c] * a[c]).sum::<f64>()
                - self.d.joints[k].rotor_inertia_kg_m2 * a[k];
            self.link_torque_nm[k] = link_inertia + bias[k] + gravity[k];
        }
        for k in 0..3 {
            let [low, high] = self.d.joints[k].end_stops_rad;
            let mut q_new = q[k] + dt * v[k];
            if q_new < low || q_new > high {
                q_new = q_new.clamp(low, high);
                v[k] = 0.0;
            }
            self.q_rad[k] = q_new;
        }
        self.qd_rad_s = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{apply, frames, mat_vec};

    fn description() -> Description {
        let text = include_str!("../../../arborist/data/rbe3001.yaml");
        Description::from_yaml_str(text, "rbe3001.yaml").unwrap()
    }

    fn plant_at(q: V3) -> Plant {
        Plant::new(description(), q, [1.0; 3])
    }

    fn run(p: &mut Plant, ms: u32) {
        for _ in 0..ms {
            p.step_1ms();
        }
    }

    #[test]
    fn an_arm_at_stop_stays_where_it_was_put_unless_its_load_beats_the_friction() {
        for q in [[0.0; 3], [0.3, 0.8, 0.4]] {
            let mut p = plant_at(q);
            p.set_joint_pulses_us([1500.0; 3]);
            run(&mut p, 500);
            assert_eq!(p.q_rad(), q, "held by the servos' friction");
            let cell = p.link_torque_nm();
            let g = p.gravity_nm();
            for k in 0..3 {
                assert!((cell[k] - g[k]).abs() < 1e-6, "the load cell feels gravity");
            }
        }
        let mut p = plant_at([0.0, 0.8, 0.0]);
        p.set_payload(1.0);
        run(&mut p, 500);
        assert!(
            p.q_rad()[1] < 0.7,
            "a heavy payload back-drives the shoulder"
        );
        assert!(
            p.qd_rad_s()[1] > -1.0,
            "slowly: the braked motor's back-EMF damps the fall"
        );
    }

    #[test]
    fn full_drive_runs_a_free_joint_near_its_no_load_speed_and_into_its_end_stop() {
        let d = description();
        let j = &d.joints[0];
        let expected = (j.stall_torque_nm - j.coulomb_friction_nm)
            / (j.back_emf_damping_nm_s_rad() + j.viscous_friction_nm_s_rad);
        let mut p = plant_at([0.0; 3]);
        p.set_joint_pulses_us([1700.0, 1500.0, 1500.0]);
        run(&mut p, 200);
        let speed = p.qd_rad_s()[0];
        assert!(
            (speed - expected).abs() < 0.02 * expected,
            "{speed} vs {expected}"
        );
        run(&mut p, 2000);
        assert_eq!(p.q_rad()[0], j.end_stops_rad[1], "stopped by the hard stop");
        assert!(
            p.q_rad()[0] > j.upper_rad,
            "the stop lies beyond the joint limit"
        );
        let mut reversed = Plant::new(description(), [0.0; 3], [-1.0, 1.0, 1.0]);
        reversed.set_joint_pulses_us([1700.0, 1500.0, 1500.0]);
        run(&mut reversed, 100);
        assert!(
            reversed.qd_rad_s()[0] < -1.0,
            "reversed wiring turns the other way"
        );
    }

    #[test]
    fn a_servo_takes_a_new_pulse_only_at_the_next_pwm_period() {
        let mut p = plant_at([0.0; 3]);
        p.set_joint_pulses_us([1500.0; 3]);
        run(&mut p, 1);
        p.set_joint_pulses_us([1700.0, 1500.0, 1500.0]);
        run(&mut p, 3);
        assert_eq!(p.drive_fraction()[0], 0.0, "still acting on the stop pulse");
        assert_eq!(p.qd_rad_s()[0], 0.0);
        run(&mut p, 2);
        assert_eq!(p.drive_fraction()[0], 1.0, "the 5 ms period's next pulse");
    }

    #[test]
    fn the_deadband_drives_nothing() {
        let mut p = plant_at([0.0; 3]);
        p.set_joint_pulses_us([1507.0, 1493.0, 1505.0]);
        run(&mut p, 300);
        assert_eq!(p.q_rad(), [0.0; 3]);
    }

    #[test]
    fn the_gripper_servo_follows_its_pulse() {
        let mut p = plant_at([0.0; 3]);
        p.set_gripper_obstruction(0.6);
        p.set_gripper_pulse_us(1100.0);
        run(&mut p, 400);
        assert!((p.gripper_opening() - 0.6).abs() < 1e-9);
    }

    #[test]
    fn energy_is_conserved_without_friction_damping_or_drive() {
        let mut d = description();
        for j in d.joints.iter_mut() {
            j.viscous_friction_nm_s_rad = 0.0;
            j.coulomb_friction_nm = 0.0;
            j.no_load_speed_rad_s = 1e12; // no back-EMF damping
        }
        let mut p = Plant::new(d, [0.2, 1.2, 0.5], [1.0; 3]);
        p.qd_rad_s = [1.5, 0.0, 0.0];
        let energy = |p: &Plant| {
            let (m, _, _) = dynamics(&p.d, &p.q_rad, &p.qd_rad_s, 0.0);
            let kinetic = 0.5
                * (0..3)
                    .map(|r| p.qd_rad_s[r] * mat_vec(&m, &p.qd_rad_s)[r])
                    .sum::<f64>();
            let f = frames(&p.d, &p.q_rad);
            let potential: f64 = (0..3)
                .map(|i| {
                    p.d.joints[i].link_mass_kg
                        * p.d.gravity_m_s2
                        * apply(&f[i + 1], p.d.joints[i].link_com_m)[2]
                })
                .sum();
            kinetic + potential
        };
        let e0 = energy(&p);
        run(&mut p, 100);
        let e1 = energy(&p);
        assert!((e1 - e0).abs() < 0.01 * e0.abs().max(0.1), "{e0} -> {e1}");
    }
}
