//! `arborist._firmware`: the arborist firmware core and a physical model of the arm, as a Python
//! extension. `Firmware(seed=0, robot_yaml=None)` answers 64-byte reports exactly as the board
//! does over USB, and `step(ms)` advances firmware and plant in simulated time.

// Per-joint arrays are indexed together by joint; that reads clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod plant;
pub mod sim;

#[cfg(feature = "python")]
mod python;
