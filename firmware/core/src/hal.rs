//! The hardware the firmware drives, behind traits: the board implements them with its
//! peripherals, the simulator with its plant model, the tests with fakes.

use crate::params::JOINTS;

/// Absolute joint encoders (AS5050 on the board).
pub trait Encoders {
    /// Raw absolute reading of each joint, ticks in `0..ticks_per_rev`.
    fn read_raw_ticks(&mut self) -> [u32; JOINTS];
}

/// Joint motor drivers.
pub trait Motors {
    /// Command each joint's motor torque, N·m (already saturated by the firmware).
    fn set_torques(&mut self, torque_nm: [f32; JOINTS]);
}

/// Strain-gauge load cells on the joints, read through the ADC.
pub trait LoadCells {
    /// One sample of each joint's load cell, raw ADC counts.
    fn read_counts(&mut self) -> [f32; JOINTS];
}

/// The gripper servo.
pub trait GripperServo {
    /// Start moving the jaw fully open (`true`) or closed (`false`).
    fn command(&mut self, open: bool);
    /// The jaw's present opening, 0 closed .. 1 open.
    fn opening(&self) -> f32;
}

/// Monotonic time since reset.
pub trait Clock {
    /// Milliseconds since reset.
    fn now_ms(&self) -> u64;
}

/// Everything the firmware needs; implemented for any type with all five parts.
pub trait Hardware: Encoders + Motors + LoadCells + GripperServo + Clock {}

impl<T: Encoders + Motors + LoadCells + GripperServo + Clock> Hardware for T {}
