//! The safety rules the control tick applies, each small enough to test alone: the outputs at
//! stop (power-up, disabled, panic), the cut of drive toward a joint limit, and the runaway
//! guard that catches a joint driven away from its setpoint (a reversed motor or encoder).

use crate::params::{RobotParams, JOINTS};

/// Every joint servo's stop pulse, µs: what the outputs hold from power-up until enabled, when
/// disabled, and what the board's panic handler writes before it halts.
pub fn stop_pulses_us(params: &RobotParams) -> [f32; JOINTS] {
    [params.servo.stop(); JOINTS]
}

/// The command `u` with any drive further past a limit removed: measured beyond `upper_rad`
/// only negative commands pass, below `lower_rad` only positive ones. Returns the command and
/// whether the joint is beyond a limit.
pub fn cut_toward_limit(u: f32, position_rad: f32, lower_rad: f32, upper_rad: f32) -> (f32, bool) {
    if position_rad > upper_rad {
        (u.min(0.0), true)
    } else if position_rad < lower_rad {
        (u.max(0.0), true)
    } else {
        (u, false)
    }
}

/// The joint is driven toward its setpoint yet moves away from it, for `RUNAWAY_MS` in a row:
/// with a correct polarity a drive toward the setpoint turns the joint toward it, so this is a
/// reversed motor or encoder (or a joint overpowered), and the drive only makes it worse.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RunawayGuard {
    /// Consecutive ticks the condition held, ms.
    run_ms: u32,
}

impl RunawayGuard {
    /// How long the condition must hold, ms. Longer than an overshoot's braking phase.
    pub const RUNAWAY_MS: u32 = 100;
    /// Only errors above this count, rad (a hold's small oscillation never trips it).
    pub const MIN_ERROR_RAD: f32 = 0.05;
    /// Only speeds above this count, rad/s.
    pub const MIN_SPEED_RAD_S: f32 = 0.2;
    /// Only commands above this count (the deadband push alone never trips it).
    pub const MIN_COMMAND: f32 = 0.1;

    /// Feed one 1 ms tick: the error setpoint − position (rad), the measured speed (rad/s) and
    /// the command driven (before polarity). True once the joint has run away.
    pub fn update(&mut self, error_rad: f32, speed_rad_s: f32, command: f32) -> bool {
        let toward = command * error_rad > 0.0 && libm::fabsf(command) >= Self::MIN_COMMAND;
        let away =
            speed_rad_s * error_rad < 0.0 && libm::fabsf(speed_rad_s) >= Self::MIN_SPEED_RAD_S;
        if toward && away && libm::fabsf(error_rad) >= Self::MIN_ERROR_RAD {
            self.run_ms = self.run_ms.saturating_add(1);
        } else {
            self.run_ms = 0;
        }
        self.run_ms >= Self::RUNAWAY_MS
    }

    /// Start over (a new setpoint, a disabled drive).
    pub fn reset(&mut self) {
        self.run_ms = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_is_one_and_a_half_milliseconds_on_every_joint() {
        assert_eq!(stop_pulses_us(&RobotParams::BUILT_IN), [1500.0; JOINTS]);
    }

    #[test]
    fn drive_toward_a_passed_limit_is_cut_and_back_is_kept() {
        assert_eq!(cut_toward_limit(0.5, 2.0, -1.0, 1.5), (0.0, true));
        assert_eq!(cut_toward_limit(-0.5, 2.0, -1.0, 1.5), (-0.5, true));
        assert_eq!(cut_toward_limit(-0.5, -1.2, -1.0, 1.5), (0.0, true));
        assert_eq!(cut_toward_limit(0.3, -1.2, -1.0, 1.5), (0.3, true));
        assert_eq!(cut_toward_limit(0.3, 0.0, -1.0, 1.5), (0.3, false));
    }

    #[test]
    fn a_reversed_joint_trips_the_guard_and_an_overshoot_does_not() {
        // Reversed: pushed up (error > 0, u > 0) but moving down, faster and faster.
        let mut guard = RunawayGuard::default();
        let tripped = (0..200).position(|t| guard.update(0.1 + t as f32 * 1e-3, -0.5, 0.8));
        assert_eq!(tripped, Some(RunawayGuard::RUNAWAY_MS as usize - 1));
        // Overshoot: past the target (error < 0) still moving up, braked for 50 ms, then back.
        let mut guard = RunawayGuard::default();
        for t in 0..50 {
            assert!(!guard.update(-0.06, 0.5, -0.6), "tick {t}");
        }
        assert!(!guard.update(-0.06, -0.3, -0.6));
    }
}
