//! A joint's continuous-rotation hobby servo, as the plant sees it: the pulse width it receives
//! sets the motor voltage (a deadband around stop, full supply at `full_drive_us` off stop), and
//! the motor is a voltage-driven DC motor behind the servo's gearbox and the 36:84 joint gear.
//! At the joint: torque = stall_torque * (v - qd / no_load_speed), with v the applied fraction
//! of the supply in -1..1; the back-EMF term is the damping that makes it a speed source.
//! At stop (v = 0) the servo's H-bridge brakes the motor: the back-EMF damping still acts.

use arborist_description::{Drive, Joint};

/// One joint's servo drive, in joint units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoMotor {
    stop_us: f64,
    deadband_us: f64,
    full_drive_us: f64,
    /// Joint torque at full drive against a stalled joint, N·m.
    stall_nm: f64,
    /// Joint speed at full drive with no load, rad/s.
    no_load_rad_s: f64,
    /// +1 when a pulse above stop turns the joint toward +q (as wired), else -1.
    sign: f64,
}

impl ServoMotor {
    /// The servo of `joint`, wired so that a pulse above stop turns the joint toward
    /// `sign` * (+q).
    pub fn new(drive: &Drive, joint: &Joint, sign: f64) -> Self {
        ServoMotor {
            stop_us: drive.stop_pulse_us,
            deadband_us: joint.servo.deadband_us,
            full_drive_us: joint.servo.full_drive_us,
            stall_nm: joint.stall_torque_nm,
            no_load_rad_s: joint.no_load_speed_rad_s,
            sign,
        }
    }

    /// The fraction of the supply applied toward +q for a pulse of `pulse_us`, in -1..=1:
    /// zero within the deadband, linear beyond it, saturated at `full_drive_us` off stop.
    /// `None` (no pulse received yet) drives nothing.
    pub fn drive_fraction(&self, pulse_us: Option<f64>) -> f64 {
        let Some(pulse) = pulse_us.filter(|p| p.is_finite()) else {
            return 0.0;
        };
        let offset = pulse - self.stop_us;
        let beyond = (offset.abs() - self.deadband_us).max(0.0);
        let fraction = (beyond / (self.full_drive_us - self.deadband_us)).min(1.0);
        self.sign * fraction.copysign(offset)
    }

    /// Joint torque at supply fraction `fraction` and joint speed `qd_rad_s`, N·m.
    pub fn torque_nm(&self, fraction: f64, qd_rad_s: f64) -> f64 {
        self.stall_nm * fraction - self.damping_nm_s_rad() * qd_rad_s
    }

    /// The back-EMF damping at the joint, N·m·s/rad.
    pub fn damping_nm_s_rad(&self) -> f64 {
        self.stall_nm / self.no_load_rad_s
    }

    /// Joint torque at full drive against a stalled joint, N·m.
    pub fn stall_nm(&self) -> f64 {
        self.stall_nm
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arborist_description::Description;

    fn motor(sign: f64) -> ServoMotor {
        let text = include_str!("../../../arborist/data/rbe3001.yaml");
        let d = Description::from_yaml_str(text, "rbe3001.yaml").unwrap();
        ServoMotor::new(&d.drive, &d.joints[1], sign)
    }

    #[test]
    fn the_pulse_sets_the_voltage_with_a_deadband_and_saturation() {
        let m = motor(1.0);
        assert_eq!(m.drive_fraction(None), 0.0);
        assert_eq!(m.drive_fraction(Some(1500.0)), 0.0);
        assert_eq!(
            m.drive_fraction(Some(1507.0)),
            0.0,
            "inside the 8 us deadband"
        );
        assert!(
            m.drive_fraction(Some(1510.0)) > 0.0,
            "the course's 10 us minimum drives"
        );
        assert!((m.drive_fraction(Some(1700.0)) - 1.0).abs() < 1e-12);
        assert_eq!(
            m.drive_fraction(Some(2000.0)),
            1.0,
            "saturated beyond full drive"
        );
        assert!((m.drive_fraction(Some(1300.0)) + 1.0).abs() < 1e-12);
        assert!((m.drive_fraction(Some(1604.0)) - 0.5).abs() < 1e-12);
        assert_eq!(
            motor(-1.0).drive_fraction(Some(1700.0)),
            -1.0,
            "reversed wiring"
        );
    }

    proptest::proptest! {
        /// The supply fraction stays in -1..=1 and never falls as the pulse widens.
        #[test]
        fn the_drive_is_bounded_and_monotonic(a in 0.0f64..4000.0, b in 0.0f64..4000.0) {
            let m = motor(1.0);
            let (lo, hi) = (a.min(b), a.max(b));
            let (f_lo, f_hi) = (m.drive_fraction(Some(lo)), m.drive_fraction(Some(hi)));
            proptest::prop_assert!((-1.0..=1.0).contains(&f_lo) && f_lo <= f_hi);
        }
    }

    #[test]
    fn a_dc_motor_stalls_at_full_torque_and_runs_free_at_no_load_speed() {
        let m = motor(1.0);
        assert!((m.torque_nm(1.0, 0.0) - m.stall_nm()).abs() < 1e-12);
        let free = m.stall_nm() / m.damping_nm_s_rad();
        assert!(m.torque_nm(1.0, free).abs() < 1e-9);
        assert!(m.torque_nm(0.0, 1.0) < 0.0, "a braked motor resists motion");
    }
}
