//! The hardware the firmware drives, at the level of the chips: 16-bit SPI frames to each
//! joint's encoder, servo pulse widths, ADC counts, a millisecond clock, a small flash page and
//! the reset cause. The board implements these with its peripherals, the simulator by emulating
//! the chips (an encoder that answers one frame late, servos that take pulse widths), the tests
//! with fakes; the decode and drive code in [`crate::drivers`] runs unchanged on all three.

use crate::params::JOINTS;

/// An SPI transfer that did not complete (timeout, mode fault, overrun).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BusError;

/// The joint encoders' SPI links: one bus (or one chip select) per joint.
pub trait EncoderBus {
    /// Exchange one 16-bit frame with joint `joint`'s encoder (0..JOINTS): chip select low,
    /// `mosi` clocked out MSB first while the chip's frame is clocked in, chip select high.
    /// Returns the frame the chip sent, which answers the *previous* frame's command.
    fn transfer(&mut self, joint: usize, mosi: u16) -> Result<u16, BusError>;
}

/// The servo pulse outputs (TIM1 CH1..3 for the joints, the gripper's channel on PB10).
pub trait ServoOutputs {
    /// Set each joint servo's pulse width, µs (the firmware sends 1300..=1700; 1500 is stop).
    fn set_joint_pulses_us(&mut self, pulse_us: [f32; JOINTS]);
    /// Set the gripper servo's pulse width, µs.
    fn set_gripper_pulse_us(&mut self, pulse_us: f32);
}

/// The 12-bit ADC the load-cell amplifiers feed.
pub trait LoadCellAdc {
    /// One conversion of joint `joint`'s load-cell input, raw counts (0..=4095), or `None` if
    /// the conversion did not finish.
    fn convert(&mut self, joint: usize) -> Option<u16>;
}

/// Monotonic time since reset.
pub trait Clock {
    /// Milliseconds since reset.
    fn now_ms(&self) -> u64;
}

/// Bytes in the persistent page (the calibration record, see [`crate::storage`]).
pub const STORAGE_BYTES: usize = 32;

/// A flash write that failed (erase or program error, verify mismatch).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StorageError;

/// A small page of non-volatile memory (a flash sector on the board) that survives resets.
pub trait Storage {
    /// The page's present contents (erased flash reads 0xFF).
    fn read_page(&mut self) -> [u8; STORAGE_BYTES];
    /// Replace the page's contents. May stall the caller (a sector erase takes up to 0.5 s).
    fn write_page(&mut self, page: &[u8; STORAGE_BYTES]) -> Result<(), StorageError>;
}

/// Why the board last reset.
pub trait ResetCause {
    /// True when the independent watchdog (IWDG) caused the last reset.
    fn reset_by_watchdog(&self) -> bool;
}

/// Everything the firmware needs; implemented for any type with all the parts.
pub trait Hardware: EncoderBus + ServoOutputs + LoadCellAdc + Clock + Storage + ResetCause {}

impl<T: EncoderBus + ServoOutputs + LoadCellAdc + Clock + Storage + ResetCause> Hardware for T {}
