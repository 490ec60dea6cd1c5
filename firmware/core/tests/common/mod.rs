//! Fake hardware for the core's host tests, at the chip level like the board and the simulator:
//! encoders that answer each SPI frame one frame late (and can be told to send any frame),
//! servo outputs that record the pulses, ADC counts the test sets, a clock, a flash page.
//! At power-up it reads what the simulator's built-in arm (arm_seed 0, fresh flash) reads before
//! its first step, so the shared vectors replay on both.
#![allow(dead_code)]

use arborist_core::drivers::encoder::{self, EncoderFault};
use arborist_core::hal::{
    BusError, Clock, EncoderBus, LoadCellAdc, ResetCause, ServoOutputs, Storage, StorageError,
    STORAGE_BYTES,
};
use arborist_core::RobotParams;

/// Raw encoder counts at power-up: the simulator's arm_seed-0 magnets (494.4, 1537.6, 2184.2
/// counts, `ArmBuild::magnet_offsets_counts`) at the calibration pose, rounded by the chip.
/// tests/test_firmware_vectors.py replays the vectors on the simulator: it fails if these drift.
pub const POWER_UP_RAW: [u16; 3] = [494, 1538, 2184];
/// Load-cell counts at power-up: the description's offsets plus the links' weight at the
/// calibration pose (the shoulder's 0.56 N·m is 100 counts), noise-free before the first step.
pub const POWER_UP_COUNTS: [u16; 3] = [2285, 1740, 2330];

/// One AS5055A-class chip: the reply to a frame's command comes with the next frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FakeChip {
    /// The magnet's angle, chip counts 0..4096.
    pub angle: u16,
    /// The reply the next frame clocks out.
    pending: u16,
    /// Sent instead of the angle for this many reads, then the chip is healthy again.
    pub fault: Option<(EncoderFault, u32)>,
    /// Sent instead of the next angle reply, once (any frame, for property tests).
    pub next_reply: Option<u16>,
    /// The bus fails.
    pub dead: bool,
}

impl FakeChip {
    pub fn new(angle: u16) -> Self {
        FakeChip {
            angle,
            pending: 0,
            fault: None,
            next_reply: None,
            dead: false,
        }
    }

    fn transfer(&mut self, mosi: u16) -> Result<u16, BusError> {
        if self.dead {
            return Err(BusError);
        }
        let reply = self.pending;
        self.pending = match mosi {
            encoder::READ_ANGLE => {
                if let Some(frame) = self.next_reply.take() {
                    frame
                } else if let Some((kind, left)) = self.fault {
                    self.fault = (left > 1).then_some((kind, left - 1));
                    encoder::encode_fault(self.angle, kind)
                } else {
                    encoder::encode_angle(self.angle)
                }
            }
            encoder::CLEAR_ERROR => encoder::encode_angle(0),
            _ => 0,
        };
        Ok(reply)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct FakeHardware {
    pub chips: [FakeChip; 3],
    pub counts: [u16; 3],
    pub joint_pulses_us: [f32; 3],
    pub gripper_pulse_us: f32,
    pub now_ms: u64,
    pub page: [u8; STORAGE_BYTES],
    pub flash_fails: bool,
    pub flash_writes: u32,
    pub iwdg_reset: bool,
}

impl FakeHardware {
    /// Put joint j's magnet at `ticks` (the built-in arm: 4096 ticks = chip counts).
    pub fn set_raw(&mut self, j: usize, ticks: i32) {
        self.chips[j].angle = ticks.rem_euclid(4096) as u16;
    }
}

impl EncoderBus for FakeHardware {
    fn transfer(&mut self, joint: usize, mosi: u16) -> Result<u16, BusError> {
        self.chips[joint].transfer(mosi)
    }
}

impl ServoOutputs for FakeHardware {
    fn set_joint_pulses_us(&mut self, pulse_us: [f32; 3]) {
        self.joint_pulses_us = pulse_us;
    }
    fn set_gripper_pulse_us(&mut self, pulse_us: f32) {
        self.gripper_pulse_us = pulse_us;
    }
}

impl LoadCellAdc for FakeHardware {
    fn convert(&mut self, joint: usize) -> Option<u16> {
        Some(self.counts[joint])
    }
}

impl Clock for FakeHardware {
    fn now_ms(&self) -> u64 {
        self.now_ms
    }
}

impl Storage for FakeHardware {
    fn read_page(&mut self) -> [u8; STORAGE_BYTES] {
        self.page
    }
    fn write_page(&mut self, page: &[u8; STORAGE_BYTES]) -> Result<(), StorageError> {
        if self.flash_fails {
            return Err(StorageError);
        }
        self.flash_writes += 1;
        self.page = *page;
        Ok(())
    }
}

impl ResetCause for FakeHardware {
    fn reset_by_watchdog(&self) -> bool {
        self.iwdg_reset
    }
}

/// The shipped robot description.
pub fn description() -> arborist_description::Description {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../arborist/data/rbe3001.yaml"
    );
    arborist_description::Description::from_path(std::path::Path::new(path)).unwrap()
}

/// The built-in arm at power-up, as the simulator presents it (fresh flash).
pub fn power_up() -> FakeHardware {
    FakeHardware {
        chips: POWER_UP_RAW.map(FakeChip::new),
        counts: POWER_UP_COUNTS,
        joint_pulses_us: [0.0; 3],
        gripper_pulse_us: 0.0,
        now_ms: 0,
        page: [0xFF; STORAGE_BYTES],
        flash_fails: false,
        flash_writes: 0,
        iwdg_reset: false,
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

/// Advance `ms` control ticks.
pub fn run(fw: &mut Fw, ms: u64) {
    for _ in 0..ms {
        fw.hardware_mut().now_ms += 1;
        fw.tick();
    }
}

/// A valid pid_config report with the built-in gains and defaults; `with` overrides slots.
pub fn config(with: &[(usize, f32)]) -> Vec<u8> {
    use arborist_core::spec::pid_config::request as r;
    let p = RobotParams::BUILT_IN;
    let mut slots = Vec::new();
    for j in 0..3 {
        slots.extend([
            (r::KP[j], p.joints[j].gains.kp),
            (r::KI[j], p.joints[j].gains.ki),
            (r::KD[j], p.joints[j].gains.kd),
        ]);
    }
    slots.extend([
        (r::GRAVITY_COMPENSATION, 1.0),
        (r::LOAD_CELL_SAMPLES, p.load_cell_samples as f32),
        (r::WATCHDOG_MS, p.watchdog_ms as f32),
        (r::FEEDFORWARD_TTL_MS, 100.0),
        (r::PAYLOAD_KG, 0.0),
        (r::POLARITY_MASK, 0.0),
    ]);
    slots.extend_from_slice(with);
    report(arborist_core::spec::pid_config::ID, &slots)
}

/// Calibrate so the present pose reads zero (relative mode with the present positions).
pub fn calibrate_here(fw: &mut Fw) {
    use arborist_core::spec::{calibration, status};
    let now = decode(&fw.handle(&report(status::ID, &[])));
    let p = status::reply::POSITION;
    let c = calibration::request::POSITION;
    let reply = decode(&fw.handle(&report(
        calibration::ID,
        &[
            (c[0], now.slots[p[0]]),
            (c[1], now.slots[p[1]]),
            (c[2], now.slots[p[2]]),
        ],
    )));
    assert_eq!(reply.id, calibration::ID);
}

/// An enabled setpoint at `ticks` with velocity feed-forward `velocity` (ticks/s).
pub fn enabled_setpoint(ticks: [f32; 3], velocity: [f32; 3]) -> Vec<u8> {
    use arborist_core::spec::setpoint::{request as r, ID};
    let mut slots = vec![(r::ENABLE, 1.0)];
    for j in 0..3 {
        slots.push((r::POSITION[j], ticks[j]));
        slots.push((r::VELOCITY[j], velocity[j]));
    }
    report(ID, &slots)
}
