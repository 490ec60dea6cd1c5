//! The arborist arm firmware, written once: the wire protocol, the servers, the 1 kHz joint PID
//! on servo commands with gravity and velocity feed-forward, the chip-level drivers (encoder
//! frames, servo pulses, ADC counts), calibration kept in flash, load-cell averaging and the
//! safety rules (outputs at stop until enabled, encoder faults, limits, runaway, watchdog).
//!
//! `no_std`, no allocation, no `unsafe`, and no panic on any input. The hardware sits behind the
//! chip-level traits in [`hal`], so the same [`Firmware`] runs on the NUCLEO-F746ZG board, inside
//! the simulator (`arborist._firmware`, which emulates the chips) and in the host tests here.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]
// Per-joint arrays (setpoints, gains, readings) are indexed together by joint; that reads clearer.
#![allow(clippy::needless_range_loop)]

pub mod drivers;
pub mod filters;
pub mod firmware;
pub mod gravity;
pub mod hal;
pub mod identity;
pub mod model;
pub mod params;
pub mod pid;
pub mod report;
pub mod safety;
pub mod spec;
pub mod storage;
pub mod velocity;

pub use firmware::{Config, Firmware, State};
pub use params::{Dh, Gains, JointParams, RobotParams, JOINTS};
pub use report::{Reject, Report};
