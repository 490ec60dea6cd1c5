//! `arborist._firmware`: the arborist firmware core on an emulated board and arm, as a Python
//! extension. `Firmware(seed=0, robot_yaml=None, **options)` answers 64-byte reports exactly as
//! the board does over USB, and `step(ms)` advances firmware and plant in simulated time. The
//! board is emulated at chip level (`board`: SPI encoder frames, servo pulse widths, ADC counts,
//! a flash page), so the firmware's own decode and drive code runs.

// Per-joint arrays are indexed together by joint; that reads clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod board;
pub mod dynamics;
pub mod encoder_chip;
pub mod flash;
pub mod gripper;
pub mod plant;
pub mod servo_motor;
pub mod sim;

#[cfg(feature = "python")]
mod python;
