//! Joint speed from a quantised encoder (4096 ticks a revolution, read every 1 ms), by tick
//! intervals: the speed is the ticks between two tick *edges* (the instants the count changed)
//! over the time between them. At 0.05 rad/s the count changes every ~31 ms; a 1 ms difference
//! would read 0 or 1000 ticks/s (1.53 rad/s) and a short filter of it jumps 0 <-> 0.31 rad/s,
//! while the edge interval reads 32–33 ticks/s throughout.
//!
//! - The span between edges grows with the speed: the estimate uses the oldest remembered edge
//!   (up to [`EDGES`] edges back, no older than [`WINDOW_MS`]) of the present run in one
//!   direction, so fast moves average over many ticks and slow ones over one.
//! - Between edges the speed can only be lower than one tick over the time since the last edge:
//!   the estimate decays as 1/t once that bound is below it, and is 0 after [`STOP_MS`].
//! - A change of direction starts a new run: the first edge back gives 0 (a count dithering
//!   between two ticks at rest reads 0).

/// Edges remembered per joint.
pub const EDGES: usize = 32;
/// Oldest edge used, ms.
pub const WINDOW_MS: u64 = 100;
/// No edge for this long: the joint is at rest, ms.
pub const STOP_MS: u64 = 500;

/// One joint's tick-interval speed estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickIntervalVelocity {
    /// Unwrapped count and time of the remembered edges of the present run, oldest first.
    edges: [(i32, u64); EDGES],
    len: usize,
    /// Unwrapped count at the last reading.
    count: i32,
    /// Last raw reading (0..ticks_per_rev).
    last_raw: u32,
    /// Direction of the present run: +1, -1, or 0 before its first edge.
    direction: i32,
    /// Speed at the last edge, ticks/s.
    edge_speed: f32,
    velocity_ticks_s: f32,
}

impl TickIntervalVelocity {
    /// At rest at raw reading `raw_ticks`, time `now_ms`.
    pub fn new(raw_ticks: u32, now_ms: u64) -> Self {
        TickIntervalVelocity {
            edges: [(0, now_ms); EDGES],
            len: 1,
            count: 0,
            last_raw: raw_ticks,
            direction: 0,
            edge_speed: 0.0,
            velocity_ticks_s: 0.0,
        }
    }

    /// Feed the reading `raw_ticks` (0..ticks_per_rev) taken at `now_ms`; returns ticks/s.
    pub fn update(&mut self, raw_ticks: u32, ticks_per_rev: u32, now_ms: u64) -> f32 {
        let rev = ticks_per_rev as i64;
        let delta = (i64::from(raw_ticks) - i64::from(self.last_raw)).rem_euclid(rev);
        let delta = if delta >= (rev + 1) / 2 {
            delta - rev
        } else {
            delta
        } as i32;
        self.last_raw = raw_ticks;
        if delta != 0 {
            self.count = self.count.wrapping_add(delta);
            self.edge(delta.signum(), now_ms);
        }
        let last_edge_ms = self.edges[self.len - 1].1;
        let since_ms = now_ms.saturating_sub(last_edge_ms);
        self.velocity_ticks_s = if since_ms >= STOP_MS || self.direction == 0 {
            0.0
        } else {
            // Slower than one tick per `since`: bound the edge speed by it.
            let bound = if since_ms == 0 {
                f32::INFINITY
            } else {
                1000.0 / since_ms as f32
            };
            libm::copysignf(libm::fabsf(self.edge_speed).min(bound), self.edge_speed)
        };
        self.velocity_ticks_s
    }

    fn edge(&mut self, direction: i32, now_ms: u64) {
        if direction != self.direction {
            // A new run: this edge is its first, with no interval yet.
            self.direction = direction;
            self.edges[0] = (self.count, now_ms);
            self.len = 1;
            self.edge_speed = 0.0;
            return;
        }
        if self.len == EDGES {
            self.edges.copy_within(1.., 0);
            self.len -= 1;
        }
        self.edges[self.len] = (self.count, now_ms);
        self.len += 1;
        // The oldest edge inside the window (the newest before this one is always used).
        let oldest = (0..self.len - 1)
            .find(|&k| now_ms.saturating_sub(self.edges[k].1) <= WINDOW_MS)
            .unwrap_or(self.len - 2);
        let (count0, time0) = self.edges[oldest];
        let dt_ms = now_ms.saturating_sub(time0).max(1);
        self.edge_speed = (self.count - count0) as f32 * 1000.0 / dt_ms as f32;
    }

    /// The present estimate, ticks/s.
    pub fn velocity_ticks_s(&self) -> f32 {
        self.velocity_ticks_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const RAD_PER_TICK: f64 = std::f64::consts::TAU / 4096.0;

    /// Readings of a joint moving at `rad_s` from raw tick `start`, one per ms, for `ms`.
    fn ramp(rad_s: f64, start: f64, ms: u64) -> impl Iterator<Item = (u64, u32)> {
        (0..ms).map(move |t| {
            let ticks = start + rad_s * t as f64 * 1e-3 / RAD_PER_TICK;
            (t, ticks.floor().rem_euclid(4096.0) as u32)
        })
    }

    #[test]
    fn a_slow_ramp_reads_steadily_not_zero_or_a_tick_per_ms() {
        // 0.05 rad/s = 32.6 ticks/s: one tick every ~31 ms.
        let mut v = TickIntervalVelocity::new(1000, 0);
        let mut seen = Vec::new();
        for (t, raw) in ramp(0.05, 1000.3, 3000) {
            let rad_s = f64::from(v.update(raw, 4096, t)) * RAD_PER_TICK;
            if t > 100 {
                seen.push(rad_s);
            }
        }
        let (lo, hi) = seen
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        // Never the 0 <-> 0.31 rad/s jumps of a 1 ms difference through a 4 ms filter.
        assert!(lo > 0.045 && hi < 0.055, "estimate spans {lo}..{hi} rad/s");
    }

    #[test]
    fn a_fast_move_averages_many_ticks() {
        let mut v = TickIntervalVelocity::new(4000, 0);
        let mut last = 0.0;
        for (t, raw) in ramp(2.0, 4000.0, 500) {
            // wraps past 4096 on the way
            last = f64::from(v.update(raw, 4096, t)) * RAD_PER_TICK;
            if t > 50 {
                assert!((last - 2.0).abs() < 0.1, "{last} rad/s at {t} ms");
            }
        }
        // 32 edges at ~1.3 ticks/ms span ~24 ms: within one tick over that span (0.065 rad/s).
        assert!((last - 2.0).abs() < 0.07, "{last}");
    }

    #[test]
    fn stopping_decays_to_zero() {
        let mut v = TickIntervalVelocity::new(0, 0);
        let mut t_end = 0;
        for (t, raw) in ramp(1.0, 0.0, 200) {
            v.update(raw, 4096, t);
            t_end = t;
        }
        let raw = ramp(1.0, 0.0, 200).last().unwrap().1;
        let mut previous = f32::INFINITY;
        for t in t_end + 1..t_end + 600 {
            let speed = v.update(raw, 4096, t);
            assert!(speed <= previous + 1e-3);
            previous = speed;
        }
        assert_eq!(previous, 0.0);
    }

    #[test]
    fn a_count_dithering_at_rest_reads_zero() {
        let mut v = TickIntervalVelocity::new(100, 0);
        for t in 0..1000u64 {
            let raw = if (t / 7) % 2 == 0 { 100 } else { 101 };
            assert_eq!(v.update(raw, 4096, t), 0.0, "at {t} ms");
        }
    }

    proptest! {
        /// A constant speed is read within the quantisation of the window, either direction.
        #[test]
        fn constant_speeds_are_read(rad_s in 0.02f64..3.0, negative: bool, start in 0f64..4096.0) {
            let speed = if negative { -rad_s } else { rad_s };
            let mut v = TickIntervalVelocity::new(start.floor() as u32, 0);
            let mut last = 0.0;
            for (t, raw) in ramp(speed, start, 2000) {
                last = f64::from(v.update(raw, 4096, t)) * RAD_PER_TICK;
            }
            let tick_ms = RAD_PER_TICK / rad_s * 1000.0;
            let tolerance = speed.abs() * (1.0 / tick_ms.min(WINDOW_MS as f64)).max(0.02) + 0.01;
            prop_assert!((last - speed).abs() < tolerance, "{} vs {}", last, speed);
        }
    }
}
