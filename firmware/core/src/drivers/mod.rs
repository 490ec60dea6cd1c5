//! Chip-level drivers, shared by the board and the simulator: the AS5055A-style encoder frame
//! codec, the servo pulse mapping and the load-cell ADC scaling. Each turns the chip's raw
//! frames, pulse widths or counts into SI values (or back) and reports faults rather than
//! passing on a bad reading.

pub mod adc;
pub mod encoder;
pub mod servo;
