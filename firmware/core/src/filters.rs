//! Small signal blocks: tick wrapping, load-cell averaging, and a servo's travel ramp (the
//! simulator's gripper jaw; the board has no jaw sensor). The joint speed estimate is in
//! [`crate::velocity`].

use crate::params::JOINTS;

/// Largest number of load-cell samples that can be averaged (the spec's `load_cell_samples` max).
pub const MAX_LOAD_CELL_SAMPLES: usize = 64;

/// Signed shortest difference between two raw absolute readings, ticks in `-rev/2..rev/2`.
pub fn wrap_ticks(delta: f32, ticks_per_rev: f32) -> f32 {
    let half = ticks_per_rev * 0.5;
    let wrapped = libm::fmodf(delta + half, ticks_per_rev);
    let wrapped = if wrapped < 0.0 {
        wrapped + ticks_per_rev
    } else {
        wrapped
    };
    wrapped - half
}

/// The last `MAX_LOAD_CELL_SAMPLES` load-cell samples of each joint, sampled once per control
/// tick; the status server reports the mean of the most recent N.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadCellAverager {
    samples: [[f32; JOINTS]; MAX_LOAD_CELL_SAMPLES],
    next: usize,
    filled: usize,
}

impl LoadCellAverager {
    pub const fn new() -> Self {
        LoadCellAverager {
            samples: [[0.0; JOINTS]; MAX_LOAD_CELL_SAMPLES],
            next: 0,
            filled: 0,
        }
    }

    /// Store one sample of every joint, raw counts.
    pub fn push(&mut self, counts: [f32; JOINTS]) {
        self.samples[self.next % MAX_LOAD_CELL_SAMPLES] = counts;
        self.next = (self.next + 1) % MAX_LOAD_CELL_SAMPLES;
        self.filled = (self.filled + 1).min(MAX_LOAD_CELL_SAMPLES);
    }

    /// Mean of the most recent `n` samples (fewer if fewer were taken; zeros if none), counts.
    pub fn mean(&self, n: usize) -> [f32; JOINTS] {
        let n = n.clamp(1, MAX_LOAD_CELL_SAMPLES).min(self.filled);
        let mut sum = [0.0f32; JOINTS];
        for k in 0..n {
            let index = (self.next + MAX_LOAD_CELL_SAMPLES - 1 - k) % MAX_LOAD_CELL_SAMPLES;
            for (s, x) in sum.iter_mut().zip(self.samples[index]) {
                *s += x;
            }
        }
        if n > 0 {
            sum.iter_mut().for_each(|s| *s /= n as f32);
        }
        sum
    }
}

impl Default for LoadCellAverager {
    fn default() -> Self {
        Self::new()
    }
}

/// A hobby servo moving its jaw at constant speed: full travel in `travel_s`. The board uses it
/// to slew the servo pulse and know the jaw's opening (the servo has no feedback); the simulator
/// uses it as the jaw's physics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoRamp {
    opening: f32,
    target: f32,
    travel_s: f32,
}

impl ServoRamp {
    /// A jaw at rest at `opening` (0 closed .. 1 open), `travel_s` > 0 for full travel.
    pub fn new(opening: f32, travel_s: f32) -> Self {
        let opening = opening.clamp(0.0, 1.0);
        ServoRamp {
            opening,
            target: opening,
            travel_s: travel_s.max(1e-3),
        }
    }

    /// Start moving towards fully open (`true`) or closed.
    pub fn command(&mut self, open: bool) {
        self.target = if open { 1.0 } else { 0.0 };
    }

    /// Advance by `dt_s`.
    pub fn step(&mut self, dt_s: f32) {
        let max_step = dt_s / self.travel_s;
        let delta = (self.target - self.opening).clamp(-max_step, max_step);
        self.opening += delta;
    }

    /// Present opening, 0 closed .. 1 open.
    pub fn opening(&self) -> f32 {
        self.opening
    }

    /// The commanded end: 1 open, 0 closed.
    pub fn target(&self) -> f32 {
        self.target
    }

    /// True while the jaw has not reached its commanded end.
    pub fn moving(&self) -> bool {
        self.opening != self.target
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn wrap_is_shortest_way_round(a in 0u32..4096, b in 0u32..4096) {
            let d = wrap_ticks(b as f32 - a as f32, 4096.0);
            prop_assert!((-2048.0..2048.0).contains(&d));
            let back = (a as f32 + d).rem_euclid(4096.0);
            prop_assert!((back - b as f32).abs() < 1e-3);
        }

        #[test]
        fn averager_means_the_last_n(values in proptest::collection::vec(0f32..4096.0, 1..200),
                                     n in 1usize..=64) {
            let mut avg = LoadCellAverager::new();
            for v in &values {
                avg.push([*v, 0.0, -*v]);
            }
            let take = n.min(values.len());
            let expected: f32 = values[values.len() - take..].iter().sum::<f32>() / take as f32;
            let mean = avg.mean(n);
            prop_assert!((mean[0] - expected).abs() < 1e-2);
            prop_assert!((mean[2] + expected).abs() < 1e-2);
        }
    }

    #[test]
    fn servo_travels_in_its_travel_time() {
        let mut s = ServoRamp::new(1.0, 0.3);
        s.command(false);
        for _ in 0..299 {
            s.step(0.001);
        }
        assert!(s.moving());
        s.step(0.001);
        s.step(0.001);
        assert!(!s.moving());
        assert_eq!(s.opening(), 0.0);
    }
}
