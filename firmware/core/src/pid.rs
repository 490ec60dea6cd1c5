//! One joint's PID on joint angle (rad) producing a servo command u (-1 full reverse .. +1 full
//! forward; gains kp 1/rad, ki 1/(rad·s), kd s/rad): derivative on measurement (no kick on a
//! setpoint step), anti-windup by conditional integration (the integral only grows near the
//! target and never while it would push further into saturation), and output saturation at the
//! servo's clamp, with a feed-forward command (gravity, velocity) added inside the saturation.

use crate::params::Gains;

/// Controller memory of one joint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pid {
    /// Integral of the angle error, rad·s.
    integral_rad_s: f32,
}

/// The inputs of one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidInput {
    pub setpoint_rad: f32,
    /// Velocity feed-forward, rad/s: the derivative term acts on (this - measured speed).
    pub setpoint_velocity_rad_s: f32,
    pub position_rad: f32,
    pub velocity_rad_s: f32,
    /// Added to the PID output before saturation (gravity and velocity feed-forward), servo
    /// command units.
    pub feedforward: f32,
    /// Saturation, servo command units (> 0; 1 at the clamp).
    pub limit: f32,
    pub dt_s: f32,
}

/// The output of one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidOutput {
    /// Servo command, -limit..limit.
    pub command: f32,
    /// The unsaturated output exceeded the limit.
    pub saturated: bool,
}

/// The integral only accumulates while the angle error is inside this band, rad: far from the
/// target the proportional term alone drives the joint, so a large step does not wind the integral
/// up into an overshoot. 0.05 rad is well above what a payload makes a tuned joint sag.
pub const INTEGRATION_BAND_RAD: f32 = 0.05;

impl Pid {
    /// The integral of the angle error, rad·s.
    pub fn integral_rad_s(&self) -> f32 {
        self.integral_rad_s
    }

    /// Forget the integral (e.g. after gains change).
    pub fn reset(&mut self) {
        self.integral_rad_s = 0.0;
    }

    /// One control step.
    pub fn update(&mut self, gains: &Gains, input: &PidInput) -> PidOutput {
        let error = input.setpoint_rad - input.position_rad;
        let base = gains.kp * error
            + gains.kd * (input.setpoint_velocity_rad_s - input.velocity_rad_s)
            + input.feedforward;
        let candidate = self.integral_rad_s + error * input.dt_s;
        let unsaturated = base + gains.ki * candidate;
        // Integrate only while that does not push further into saturation.
        let winding = (libm::fabsf(unsaturated) > input.limit && unsaturated * error > 0.0)
            || libm::fabsf(error) > INTEGRATION_BAND_RAD;
        if gains.ki > 0.0 && !winding {
            // The integral alone never needs to exceed the full command range.
            let bound = input.limit / gains.ki;
            self.integral_rad_s = candidate.clamp(-bound, bound);
        } else if gains.ki <= 0.0 {
            self.integral_rad_s = 0.0;
        }
        let raw = base + gains.ki * self.integral_rad_s;
        let command = raw.clamp(-input.limit, input.limit);
        PidOutput {
            command,
            saturated: libm::fabsf(raw) > input.limit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn input(setpoint: f32, position: f32) -> PidInput {
        PidInput {
            setpoint_rad: setpoint,
            setpoint_velocity_rad_s: 0.0,
            position_rad: position,
            velocity_rad_s: 0.0,
            feedforward: 0.0,
            limit: 1.0,
            dt_s: 0.001,
        }
    }

    proptest! {
        #[test]
        fn output_never_exceeds_limit(kp in 0f32..1000.0, ki in 0f32..1000.0, kd in 0f32..100.0,
                                      sp in -3f32..3.0, q in -3f32..3.0, qd in -20f32..20.0,
                                      steps in 1usize..200) {
            let gains = Gains { kp, ki, kd };
            let mut pid = Pid::default();
            for _ in 0..steps {
                let mut i = input(sp, q);
                i.velocity_rad_s = qd;
                let out = pid.update(&gains, &i);
                prop_assert!(out.command.abs() <= 1.0);
                prop_assert!((ki * pid.integral_rad_s()).abs() <= 1.0 + 1e-3);
            }
        }
    }

    #[test]
    fn derivative_acts_on_measurement_not_setpoint_steps() {
        let gains = Gains {
            kp: 0.0,
            ki: 0.0,
            kd: 1.0,
        };
        let mut pid = Pid::default();
        assert_eq!(pid.update(&gains, &input(0.0, 0.0)).command, 0.0);
        // A setpoint step gives no derivative kick.
        assert_eq!(pid.update(&gains, &input(1.0, 0.0)).command, 0.0);
        let mut moving = input(1.0, 0.0);
        moving.velocity_rad_s = 0.5;
        assert!((pid.update(&gains, &moving).command + 0.5).abs() < 1e-6);
    }

    #[test]
    fn integrator_does_not_wind_up_while_saturated() {
        let gains = Gains {
            kp: 100.0,
            ki: 50.0,
            kd: 0.0,
        };
        let mut pid = Pid::default();
        for _ in 0..5000 {
            let out = pid.update(&gains, &input(1.0, 0.0));
            assert!(out.saturated);
        }
        // kp * error alone saturates, so the integral stayed where it was.
        assert_eq!(pid.integral_rad_s(), 0.0);
        // Once at the setpoint, the output is not stuck at the limit.
        let out = pid.update(&gains, &input(1.0, 1.0));
        assert!(out.command.abs() < 1e-6);
    }

    #[test]
    fn integral_removes_steady_error_against_a_constant_load() {
        // A stiff spring-free plant: the integral must build up the command to hold a load.
        let gains = Gains {
            kp: 2.0,
            ki: 10.0,
            kd: 0.0,
        };
        let mut pid = Pid::default();
        let mut out = 0.0;
        for _ in 0..20_000 {
            out = pid.update(&gains, &input(0.1, 0.09)).command;
            if out > 0.5 {
                break;
            }
        }
        assert!(out > 0.5, "the integral built up to hold the load");
    }
}
