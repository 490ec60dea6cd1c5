//! The arborist arm firmware, written once: the wire protocol, the servers, the 1 kHz joint PID
//! with gravity feed-forward, calibration, load-cell averaging and the host watchdog.
//!
//! `no_std`, no allocation, no `unsafe`, and no panic on any input. The hardware sits behind the
//! traits in [`hal`], so the same [`Firmware`] runs on the NUCLEO-F746ZG board and inside the
//! simulator (`arborist._firmware`), and in the host tests here.
#![no_std]
#![forbid(unsafe_code)]
// Per-joint arrays (setpoints, gains, readings) are indexed together by joint; that reads clearer.
#![allow(clippy::needless_range_loop)]

pub mod filters;
pub mod firmware;
pub mod gravity;
pub mod hal;
pub mod params;
pub mod pid;
pub mod report;
pub mod spec;

pub use firmware::{Config, Firmware, State};
pub use params::{Dh, Gains, JointParams, RobotParams, JOINTS};
pub use report::{Reject, Report};
