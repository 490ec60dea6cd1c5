//! The load-cell ADC: 12-bit conversions (0..=4095 counts). The wire protocol and the
//! description's load-cell calibration (offset_counts, scale_nm_per_count) use raw counts; the
//! course firmware read the same inputs as a 0..1 fraction (mbed's `AnalogIn::read`).

/// Resolution of the ADC, bits.
pub const BITS: u32 = 12;
/// Largest count a conversion can give.
pub const MAX_COUNTS: u16 = (1 << BITS) - 1;

/// A conversion as counts, or `None` for a value a 12-bit ADC cannot produce (a bad read).
pub fn counts(raw: u16) -> Option<f32> {
    (raw <= MAX_COUNTS).then_some(f32::from(raw))
}

/// Counts as the 0..1 fraction of full scale the course firmware used.
pub fn fraction(counts: f32) -> f32 {
    counts / f32::from(MAX_COUNTS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twelve_bit_counts() {
        assert_eq!(counts(0), Some(0.0));
        assert_eq!(counts(4095), Some(4095.0));
        assert_eq!(counts(4096), None);
        assert_eq!(fraction(4095.0), 1.0);
        // A team's rest offset of 2285 counts is 0.558 of full scale.
        assert!((fraction(2285.0) - 0.558).abs() < 1e-3);
    }
}
