//! The joint servos' pulse mapping. The joints are continuous-rotation hobby servos: the pulse
//! width is a speed/effort command, 1.5 ms = stop. The firmware's servo command u in [-1, 1]
//! maps linearly onto stop..clamp ends (the course's 1.3..1.7 ms, ±200 µs), is clamped there, and
//! a non-zero command closer to stop than the servo's deadband is pushed out to the minimum
//! offset (the course's ±10 µs), so a small correction moves the joint instead of vanishing in
//! the deadband. Exact stop is sent only for u = 0 (the controller asks for nothing, or the
//! drive is disabled) or a non-finite command.

/// The pulse widths of one servo drive, µs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoMap {
    /// Pulse at u = -1 (full reverse), µs.
    pub reverse_us: f32,
    /// Pulse at u = 0 (stop), µs.
    pub stop_us: f32,
    /// Pulse at u = +1 (full forward), µs.
    pub forward_us: f32,
    /// Smallest offset from stop a non-zero command gets, µs (>= 0).
    pub min_offset_us: f32,
}

/// A pulse width and whether the command was clamped to reach it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse {
    pub us: f32,
    /// |u| > 1: the command hit the clamp.
    pub saturated: bool,
}

impl ServoMap {
    /// The course firmware's mapping: 1.3 / 1.5 / 1.7 ms, 10 µs minimum offset.
    pub const COURSE: ServoMap = ServoMap {
        reverse_us: 1300.0,
        stop_us: 1500.0,
        forward_us: 1700.0,
        min_offset_us: 10.0,
    };

    /// The pulse for servo command `u` (see the module doc).
    pub fn pulse(&self, u: f32) -> Pulse {
        if !u.is_finite() || u == 0.0 {
            return Pulse {
                us: self.stop_us,
                saturated: false,
            };
        }
        let saturated = libm::fabsf(u) > 1.0;
        let u = u.clamp(-1.0, 1.0);
        let span = if u > 0.0 {
            self.forward_us - self.stop_us
        } else {
            self.stop_us - self.reverse_us
        };
        let offset = libm::fabsf(u) * span;
        let offset = offset.max(self.min_offset_us.min(span));
        Pulse {
            us: self.stop_us + libm::copysignf(offset, u),
            saturated,
        }
    }

    /// The stop pulse, µs.
    pub fn stop(&self) -> f32 {
        self.stop_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const M: ServoMap = ServoMap::COURSE;

    #[test]
    fn the_course_mapping() {
        assert_eq!(M.pulse(0.0).us, 1500.0);
        assert_eq!(M.pulse(1.0).us, 1700.0);
        assert_eq!(M.pulse(-1.0).us, 1300.0);
        assert_eq!(M.pulse(0.5).us, 1600.0);
        assert_eq!(M.pulse(-0.25).us, 1450.0);
    }

    #[test]
    fn commands_beyond_the_clamp_saturate() {
        assert_eq!(
            M.pulse(3.0),
            Pulse {
                us: 1700.0,
                saturated: true
            }
        );
        assert_eq!(
            M.pulse(-1.5),
            Pulse {
                us: 1300.0,
                saturated: true
            }
        );
        assert!(!M.pulse(1.0).saturated);
    }

    #[test]
    fn small_commands_are_pushed_out_of_the_deadband() {
        // 0.01 * 200 µs = 2 µs would vanish in the servo's deadband: pushed to ±10 µs.
        assert_eq!(M.pulse(0.01).us, 1510.0);
        assert_eq!(M.pulse(-1e-6).us, 1490.0);
        // 0.05 * 200 = 10 µs is the boundary; above it the mapping is linear again.
        assert_eq!(M.pulse(0.06).us, 1512.0);
    }

    #[test]
    fn stop_only_for_zero_or_garbage() {
        assert_eq!(M.pulse(f32::NAN).us, 1500.0);
        assert_eq!(M.pulse(f32::INFINITY).us, 1500.0);
        assert_eq!(M.pulse(-0.0).us, 1500.0);
    }

    proptest! {
        #[test]
        fn pulses_stay_in_the_clamp_and_keep_the_sign(u in -10f32..10.0) {
            let p = M.pulse(u).us;
            prop_assert!((1300.0..=1700.0).contains(&p));
            if u > 0.0 { prop_assert!(p >= 1510.0); }
            if u < 0.0 { prop_assert!(p <= 1490.0); }
        }

        #[test]
        fn the_mapping_is_monotonic(a in -2f32..2.0, b in -2f32..2.0) {
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            if lo != 0.0 && hi != 0.0 {
                prop_assert!(M.pulse(lo).us <= M.pulse(hi).us);
            }
        }
    }
}
