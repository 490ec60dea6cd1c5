//! Fake hardware for the core's host tests: sensors that read what the test sets, and a record
//! of what the firmware commanded. At power-up it reads exactly what the simulator's plant reads
//! before its first step (home pose, unloaded load cells, gripper open, time 0).
#![allow(dead_code)]

use arborist_core::hal::{Clock, Encoders, GripperServo, LoadCells, Motors};
use arborist_core::RobotParams;
use arborist_description::Description;

#[derive(Debug, Clone, PartialEq)]
pub struct FakeHardware {
    pub raw_ticks: [u32; 3],
    pub counts: [f32; 3],
    pub torques_nm: [f32; 3],
    pub gripper_open: bool,
    pub opening: f32,
    pub now_ms: u64,
}

impl Encoders for FakeHardware {
    fn read_raw_ticks(&mut self) -> [u32; 3] {
        self.raw_ticks
    }
}

impl Motors for FakeHardware {
    fn set_torques(&mut self, torque_nm: [f32; 3]) {
        self.torques_nm = torque_nm;
    }
}

impl LoadCells for FakeHardware {
    fn read_counts(&mut self) -> [f32; 3] {
        self.counts
    }
}

impl GripperServo for FakeHardware {
    fn command(&mut self, open: bool) {
        self.gripper_open = open;
    }
    fn opening(&self) -> f32 {
        self.opening
    }
}

impl Clock for FakeHardware {
    fn now_ms(&self) -> u64 {
        self.now_ms
    }
}

pub fn description() -> Description {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../arborist/data/rbe3001.yaml"
    );
    Description::from_path(std::path::Path::new(path)).unwrap()
}

/// The built-in arm at its home pose at power-up, as the plant presents it.
pub fn power_up() -> FakeHardware {
    let d = description();
    let ticks = f64::from(d.encoder_ticks_per_rev);
    let raw = d.home_rad.map(|q| {
        (q / std::f64::consts::TAU * ticks)
            .round()
            .rem_euclid(ticks) as u32
    });
    FakeHardware {
        raw_ticks: raw,
        counts: [0, 1, 2].map(|j| d.joints[j].load_cell.offset_counts.round() as f32),
        torques_nm: [0.0; 3],
        gripper_open: true,
        opening: 1.0,
        now_ms: 0,
    }
}

pub type Fw = arborist_core::Firmware<FakeHardware>;

pub fn firmware() -> Fw {
    arborist_core::Firmware::new(RobotParams::BUILT_IN, power_up())
}

/// A 64-byte report with `slots` (the rest zero).
pub fn report(id: u32, slots: &[(usize, f32)]) -> Vec<u8> {
    let mut r = arborist_core::Report::empty(id);
    for &(i, v) in slots {
        r.slots[i] = v;
    }
    r.encode().to_vec()
}

pub fn decode(bytes: &[u8]) -> arborist_core::Report {
    arborist_core::Report::decode(bytes).unwrap()
}
